<!-- expect-line: 5 ; expect-message: <float name="uvscale"> ; a texture scale that is not a number -->
<scene version="0.5.0">
    <texture type="checkerboard" id="checks">
        <rgb name="color0" value="0.8"/>
        <float name="uvscale" value="ten"/>
    </texture>
</scene>
