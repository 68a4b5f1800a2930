<!-- expect-line: 6 ; expect-message: unknown transform operation <translat> ; a misspelled transform operation -->
<scene version="3.0.0">
    <shape type="sphere">
        <transform name="to_world">
            <scale value="2"/>
            <translat x="1"/>
        </transform>
    </shape>
</scene>
