<!-- expect-line: 5 ; expect-message: expected three numbers "r, g, b" or one gray value, got 2 value(s) ; an rgb with two components -->
<scene version="3.0.0">
    <shape type="sphere">
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.5, 0.5"/>
        </bsdf>
    </shape>
</scene>
