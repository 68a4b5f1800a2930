<!-- expect-line: 5 ; expect-message: XML syntax error ; the <shape> opened on line 3 is never closed: </scene> on line 5 does not match it -->
<scene version="3.0.0">
    <shape type="sphere">
        <float name="radius" value="1"/>
</scene>
