<!-- expect-line: 5 ; expect-message: exactly one root ; a second root element after </scene> -->
<scene version="3.0.0">
    <shape type="sphere"/>
</scene>
<scene version="3.0.0"/>
