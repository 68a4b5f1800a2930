<!-- expect-line: 3 ; expect-message: <float> directly inside <scene> ; values belong inside an object, not the scene -->
<scene version="3.0.0">
    <float name="radius" value="1"/>
</scene>
