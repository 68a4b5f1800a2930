<!-- expect-line: 4 ; expect-message: unknown attribute 'unit' on <float>; expected one of: name, value ; an attribute Mitsuba does not know -->
<scene version="3.0.0">
    <shape type="sphere">
        <float name="radius" value="1" unit="m"/>
    </shape>
</scene>
