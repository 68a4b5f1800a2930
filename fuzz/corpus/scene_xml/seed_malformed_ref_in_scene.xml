<!-- expect-line: 4 ; expect-message: <ref> directly inside <scene> ; a ref directly in the scene -->
<scene version="3.0.0">
    <shape type="sphere" id="ball"/>
    <ref id="ball"/>
</scene>
