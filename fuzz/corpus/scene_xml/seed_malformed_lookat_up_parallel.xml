<!-- expect-line: 5 ; expect-message: parallel to the viewing direction ; up along the viewing direction -->
<scene version="3.0.0">
    <sensor type="perspective">
        <transform name="to_world">
            <lookat origin="0, 0, 0" target="0, 0, 5" up="0, 0, 1"/>
        </transform>
    </sensor>
</scene>
