<!-- expect-line: 5 ; expect-message: a blackbody is an emission spectrum ; a blackbody used as a reflectance -->
<scene version="3.0.0">
    <shape type="sphere">
        <bsdf type="diffuse">
            <spectrum type="blackbody" name="reflectance">
                <float name="temperature" value="3000"/>
            </spectrum>
        </bsdf>
    </shape>
</scene>
