<!-- expect-line: 5 ; expect-message: <rotate> axis is zero ; a rotation about the zero vector -->
<scene version="3.0.0">
    <shape type="sphere">
        <transform name="to_world">
            <rotate x="0" y="0" z="0" angle="30"/>
        </transform>
    </shape>
</scene>
