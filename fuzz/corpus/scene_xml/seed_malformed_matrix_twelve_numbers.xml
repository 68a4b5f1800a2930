<!-- expect-line: 5 ; expect-message: expected 16 numbers (4x4, row-major) or 9 (3x3), got 12 ; a 3x4 matrix -->
<scene version="3.0.0">
    <shape type="sphere">
        <transform name="to_world">
            <matrix value="1 0 0 0  0 1 0 0  0 0 1 0"/>
        </transform>
    </shape>
</scene>
