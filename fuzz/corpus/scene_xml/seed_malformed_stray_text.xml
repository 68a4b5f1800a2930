<!-- expect-line: 4 ; expect-message: unexpected text 'radius = 1' ; text content where only elements are allowed -->
<scene version="3.0.0">
    <shape type="sphere">
        radius = 1
    </shape>
</scene>
