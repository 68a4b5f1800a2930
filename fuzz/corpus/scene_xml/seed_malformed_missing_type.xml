<!-- expect-line: 3 ; expect-message: <bsdf> has no type attribute ; an object without a type -->
<scene version="3.0.0">
    <bsdf id="white">
        <rgb name="reflectance" value="0.8"/>
    </bsdf>
</scene>
