<!-- expect-line: 2 ; expect-file: parts/not_a_scene.xml ; expect-message: root element is <shape> (included from ; an included file whose root is not <scene> -->
<scene version="3.0.0">
    <include filename="parts/not_a_scene.xml"/>
</scene>
