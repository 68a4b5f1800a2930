<!-- expect-line: 4 ; expect-message: <float> has no name attribute ; a value without a name -->
<scene version="3.0.0">
    <shape type="sphere">
        <float value="1"/>
    </shape>
</scene>
