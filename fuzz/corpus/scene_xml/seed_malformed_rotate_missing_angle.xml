<!-- expect-line: 5 ; expect-message: <rotate> has no angle ; a rotation without an angle -->
<scene version="3.0.0">
    <shape type="sphere">
        <transform name="to_world">
            <rotate y="1"/>
        </transform>
    </shape>
</scene>
