<!-- expect-line: 5 ; expect-message: in any of the folders searched ; a file found neither in the search path nor next to this file (the message lists both folders) -->
<scene version="3.0.0">
    <path value="parts"/>
    <shape type="obj">
        <string name="filename" value="no_such_mesh.obj"/>
    </shape>
</scene>
