<!-- expect-line: 4 ; expect-message: has both value and x/y/z ; value and x/y/z mixed on one point -->
<scene version="3.0.0">
    <shape type="sphere">
        <point name="center" value="1, 2, 3" y="2"/>
    </shape>
</scene>
