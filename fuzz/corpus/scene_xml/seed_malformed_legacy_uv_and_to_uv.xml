<!-- expect-line: 4 ; expect-message: and a to_uv transform ; Mitsuba 0.5's uoffset together with a to_uv transform -->
<scene version="0.5.0">
    <texture type="checkerboard" id="checks">
        <float name="uoffset" value="0.5"/>
        <transform name="toUV">
            <scale value="2"/>
        </transform>
    </texture>
</scene>
