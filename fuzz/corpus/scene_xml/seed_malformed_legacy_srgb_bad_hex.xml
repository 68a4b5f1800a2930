<!-- expect-line: 4 ; expect-message: six hexadecimal digits ; an sRGB colour with a non-hexadecimal digit -->
<scene version="0.5.0">
    <bsdf type="diffuse" id="paint">
        <srgb name="reflectance" value="#12345g"/>
    </bsdf>
</scene>
