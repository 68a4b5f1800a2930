<!-- expect-line: 4 ; expect-message: transform operations go inside <transform> ; a translate directly in a shape -->
<scene version="3.0.0">
    <shape type="sphere">
        <translate x="1"/>
    </shape>
</scene>
