<!-- expect-line: 2 ; a scene without a sensor (the error points at the scene element) -->
<scene version="3.0.0">
  <shape type="rectangle"/>
</scene>
