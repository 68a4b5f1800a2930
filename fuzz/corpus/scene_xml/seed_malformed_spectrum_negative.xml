<!-- expect-line: 6 ; expect-message: is negative; expected non-negative spectral values ; a negative spectral radiance -->
<scene version="3.0.0">
    <shape type="sphere">
        <emitter type="area">
            <spectrum name="radiance"
                      value="400:2, 500:-1, 600:2"/>
        </emitter>
    </shape>
</scene>
