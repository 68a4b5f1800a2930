<!-- expect-line: 4 ; expect-message: film 'ldrfilm' ; Mitsuba 0.5's tone-mapped film, which lfsim does not have -->
<scene version="0.5.0">
    <sensor type="perspective">
        <film type="ldrfilm">
            <integer name="width" value="64"/>
        </film>
    </sensor>
</scene>
