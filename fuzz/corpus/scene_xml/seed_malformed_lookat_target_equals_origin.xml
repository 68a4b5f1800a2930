<!-- expect-line: 7 ; expect-message: <lookat> target equals origin ; a degenerate look-at (the error points at target, line 7) -->
<scene version="3.0.0">
    <sensor type="perspective">
        <transform name="to_world">
            <lookat
                origin="1, 2, 3"
                target="1, 2, 3"
                up="0, 1, 0"/>
        </transform>
    </sensor>
</scene>
