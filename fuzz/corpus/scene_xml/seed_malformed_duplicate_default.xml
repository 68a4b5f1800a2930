<!-- expect-line: 4 ; expect-message: default 'spp' declared twice; first at ; one default declared twice in one file -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="spp" value="16"/>
</scene>
