<!-- expect-line: 4 ; expect-message: attribute 'value' of <integer name="sample_count">: expected an integer, got '2.5' ; a fraction where an integer is required -->
<scene version="3.0.0">
    <sampler type="independent">
        <integer name="sample_count" value="2.5"/>
    </sampler>
</scene>
