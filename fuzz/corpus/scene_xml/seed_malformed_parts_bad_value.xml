<!-- helper for include_error_inside.xml: a bad float on line 4 -->
<scene version="3.0.0">
    <shape type="sphere">
        <float name="radius" value="two"/>
    </shape>
</scene>
