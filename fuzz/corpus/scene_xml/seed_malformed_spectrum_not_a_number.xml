<!-- expect-line: 5 ; expect-message: attribute 'value' of <spectrum name="reflectance">: expected wavelength:value pairs ; a spectrum value that is not a number -->
<scene version="3.0.0">
    <shape type="sphere">
        <bsdf type="diffuse">
            <spectrum name="reflectance" value="400:0.2, 500:half"/>
        </bsdf>
    </shape>
</scene>
