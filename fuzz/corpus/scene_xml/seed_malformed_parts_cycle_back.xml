<!-- helper for include_cycle.xml: includes it back -->
<scene version="3.0.0">
    <include filename="../include_cycle.xml"/>
</scene>
