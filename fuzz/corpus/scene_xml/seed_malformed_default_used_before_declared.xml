<!-- expect-line: 3 ; expect-message: uses undefined $res ; a $name used above its <default> -->
<scene version="3.0.0">
    <film type="hdrfilm"><integer name="width" value="$res"/></film>
    <default name="res" value="256"/>
</scene>
