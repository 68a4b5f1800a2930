<!-- expect-line: 4 ; expect-message: expected a finite number, got '1e999' ; a float that overflows to infinity -->
<scene version="3.0.0">
    <shape type="sphere">
        <float name="radius" value="1e999"/>
    </shape>
</scene>
