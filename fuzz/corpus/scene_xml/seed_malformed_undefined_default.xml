<!-- expect-line: 5 ; expect-message: uses undefined $sppp ; a misspelled $name -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <sampler type="independent">
        <integer name="sample_count" value="$sppp"/>
    </sampler>
</scene>
