<!-- expect-line: 2 ; expect-message: <scene> has no version attribute ; the root <scene> has no version -->
<scene>
    <shape type="sphere"/>
</scene>
