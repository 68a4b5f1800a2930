<!-- expect-line: 3 ; expect-message: default name '2nd' cannot be used as $name ; a default whose name is not an identifier -->
<scene version="3.0.0">
    <default name="2nd" value="1"/>
</scene>
