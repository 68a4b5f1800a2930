<!-- expect-line: 3 ; expect-message: a top-level <bsdf> cannot have a name ; a name attribute on a direct child of the scene -->
<scene version="3.0.0">
    <bsdf type="diffuse" name="bsdf"/>
</scene>
