<!-- expect-line: 2 ; expect-message: unsupported scene version '4.0.0' ; a version newer than Mitsuba 3 -->
<scene version="4.0.0">
    <shape type="sphere"/>
</scene>
