<!-- expect-line: 3 ; expect-message: unsupported scene version '0.3.0' ; a Mitsuba 0.3 version (older than the 0.4 format the upgrade reads); the error points at the attribute on line 3 -->
<scene
       version="0.3.0">
    <shape type="sphere"/>
</scene>
