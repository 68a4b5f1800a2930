<!-- expect-line: 8 ; expect-message: reference cycle: 'a' ; two bsdfs that refer to each other (the error is at the ref that closes the cycle) -->
<scene version="3.0.0">
    <bsdf type="twosided" id="a">
        <ref id="b"/>
    </bsdf>
    <shape type="sphere"><ref id="a"/></shape>
    <bsdf type="twosided" id="b">
        <ref id="a"/>
    </bsdf>
</scene>
