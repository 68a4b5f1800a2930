<!-- expect-line: 4 ; expect-message: meshes/does_not_exist.obj ; a filename that resolves to no file (relative to this folder) -->
<scene version="3.0.0">
    <shape type="obj">
        <string name="filename" value="meshes/does_not_exist.obj"/>
    </shape>
</scene>
