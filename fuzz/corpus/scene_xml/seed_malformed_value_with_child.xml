<!-- expect-line: 5 ; expect-message: to have no children ; a value element with a nested element -->
<scene version="3.0.0">
    <shape type="sphere">
        <float name="radius" value="1">
            <float name="inner" value="2"/>
        </float>
    </shape>
</scene>
