<!-- expect-line: 4 ; expect-message: reference cycle: 'loop' ; an object referring to itself -->
<scene version="3.0.0">
    <bsdf type="twosided" id="loop">
        <ref id="loop"/>
    </bsdf>
</scene>
