<!-- expect-line: 4 ; expect-message: 'toWorld' is the Mitsuba 0.5 spelling of 'to_world' ; a Mitsuba 0.5 name in a version 3 scene -->
<scene version="3.0.0">
    <shape type="sphere">
        <transform name="toWorld">
            <translate x="1"/>
        </transform>
    </shape>
</scene>
