<!-- expect-line: 4 ; expect-file: parts/bad_value.xml ; expect-message: expected a number, got 'two' ; the error is on line 4 of the included file -->
<scene version="3.0.0">
    <integrator type="path"/>
    <include filename="parts/bad_value.xml"/>
</scene>
