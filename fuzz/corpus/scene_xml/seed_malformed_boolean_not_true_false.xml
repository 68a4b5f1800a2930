<!-- expect-line: 4 ; expect-message: expected true or false, got 'yes' ; a boolean spelled yes -->
<scene version="3.0.0">
    <shape type="rectangle">
        <boolean name="flip_normals" value="yes"/>
    </shape>
</scene>
