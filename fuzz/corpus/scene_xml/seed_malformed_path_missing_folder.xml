<!-- expect-line: 3 ; expect-message: <path> folder not found ; a search path that is not a folder (relative to this file's folder) -->
<scene version="3.0.0">
    <path value="no_such_folder"/>
    <shape type="sphere"/>
</scene>
