<!-- expect-line: 4 ; expect-message: duplicate id 'white'; first defined at ; two objects with one id -->
<scene version="3.0.0">
    <bsdf type="diffuse" id="white"/>
    <bsdf type="conductor" id="white"/>
</scene>
