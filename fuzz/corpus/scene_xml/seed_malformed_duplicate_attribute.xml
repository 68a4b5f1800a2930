<!-- expect-line: 4 ; expect-message: attribute 'value' given twice on <float> ; the same attribute twice on one element -->
<scene version="3.0.0">
    <shape type="sphere">
        <float name="radius" value="1" value="2"/>
    </shape>
</scene>
