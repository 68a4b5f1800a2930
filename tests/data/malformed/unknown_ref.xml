<!-- expect-line: 5 ; expect-message: unknown id 'gray' in <ref>; expected one of the ids defined in the scene: white, black ; a ref to an id nobody defines -->
<scene version="3.0.0">
    <bsdf type="diffuse" id="white"/>
    <bsdf type="diffuse" id="black"/>
    <shape type="sphere"><ref name="bsdf" id="gray"/></shape>
</scene>
