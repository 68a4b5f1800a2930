<!-- expect-line: 5 ; expect-message: strictNormals ; a Mitsuba 0.5 parameter without a Mitsuba 3 counterpart that would change the image -->
<scene version="0.5.0">
    <integrator type="path">
        <integer name="maxDepth" value="4"/>
        <boolean name="strictNormals" value="true"/>
    </integrator>
</scene>
