<!-- expect-line: 3 ; expect-message: attribute 'type' of <shape> is empty ; an empty type attribute -->
<scene version="3.0.0">
    <shape type=""/>
</scene>
