<!-- expect-line: 3 ; expect-message: XML syntax error ; an attribute value without quotes -->
<scene version="3.0.0">
    <shape type=sphere/>
</scene>
