<!-- expect-line: 6 ; expect-message: duplicate parameter 'radius' ; two parameters with one name (the message names line 4 too) -->
<scene version="3.0.0">
    <shape type="sphere">
        <float name="radius" value="1"/>
        <point name="center" value="0, 0, 0"/>
        <float name="radius" value="2"/>
    </shape>
</scene>
