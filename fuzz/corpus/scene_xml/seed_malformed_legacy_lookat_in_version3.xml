<!-- expect-line: 5 ; expect-message: <lookAt> is the Mitsuba 0.5 spelling of <lookat> ; a Mitsuba 0.5 tag in a version 3 scene -->
<scene version="3.0.0">
    <sensor type="perspective">
        <transform name="to_world">
            <lookAt origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
    </sensor>
</scene>
