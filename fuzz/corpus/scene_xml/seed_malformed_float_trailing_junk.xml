<!-- expect-line: 5 ; expect-message: attribute 'value' of <float name="radius">: expected a number, got '1.5cm' ; a number with a unit suffix -->
<scene version="3.0.0">
    <shape type="sphere">
        <point name="center" value="0, 0, 0"/>
        <float name="radius" value="1.5cm"/>
    </shape>
</scene>
