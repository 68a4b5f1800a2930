<!-- expect-line: 3 ; expect-message: refers to an object defined later ; Mitsuba needs the object before the ref -->
<scene version="3.0.0">
    <shape type="sphere"><ref id="white"/></shape>
    <bsdf type="diffuse" id="white"/>
</scene>
