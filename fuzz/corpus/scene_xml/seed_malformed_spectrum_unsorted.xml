<!-- expect-line: 5 ; expect-message: wavelengths must increase ; a spectrum whose wavelengths go down -->
<scene version="3.0.0">
    <shape type="sphere">
        <bsdf type="diffuse">
            <spectrum name="reflectance" value="400:0.2, 600:0.5, 500:0.4"/>
        </bsdf>
    </shape>
</scene>
