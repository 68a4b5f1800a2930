<!-- helper for include_root_not_scene.xml: its root is a shape -->
<shape type="sphere"/>
