<!-- expect-line: 2 ; expect-message: root element is <shape> ; the root element must be <scene> -->
<shape type="sphere">
    <float name="radius" value="1"/>
</shape>
