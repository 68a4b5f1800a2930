<!-- expect-line: 6 ; expect-message: unknown tag <shap> inside <scene> ; a misspelled category tag -->
<scene version="3.0.0">
    <integrator type="path"/>

    <!-- the next element is misspelled -->
    <shap type="sphere"/>
</scene>
