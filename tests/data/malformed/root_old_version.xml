<!-- expect-line: 3 ; expect-message: unsupported scene version '2.1.0' ; a Mitsuba 2 version; the error points at the attribute on line 3 -->
<scene
       version="2.1.0">
    <shape type="sphere"/>
</scene>
