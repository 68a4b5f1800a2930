<!-- expect-line: 4 ; expect-message: a <path> goes directly inside <scene> ; a search path inside a shape -->
<scene version="3.0.0">
    <shape type="obj">
        <path value="."/>
    </shape>
</scene>
