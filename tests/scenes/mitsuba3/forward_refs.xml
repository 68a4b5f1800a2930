<scene version="3.0.0">
	<!-- Every <ref> names an object defined further down, as Mitsuba 3
	     allows: a shape's bsdf, a bsdf inside a bsdf, a texture of a bsdf,
	     a shapegroup of an instance, and an area emitter of a shape.
	     forward_refs_ordered.xml is the same scene with each definition
	     before its first use. -->
	<integrator type="path">
		<integer name="max_depth" value="4"/>
	</integrator>

	<sensor type="perspective">
		<float name="fov" value="45"/>
		<transform name="to_world">
			<lookat origin="0, 1.5, 5" target="0, 0.5, 0" up="0, 1, 0"/>
		</transform>
		<sampler type="independent">
			<integer name="sample_count" value="4"/>
		</sampler>
		<film type="hdrfilm">
			<integer name="width" value="32"/>
			<integer name="height" value="24"/>
			<rfilter type="box"/>
		</film>
	</sensor>

	<shape type="rectangle" id="floor">
		<transform name="to_world">
			<rotate x="1" angle="-90"/>
			<scale value="3"/>
		</transform>
		<ref name="bsdf" id="floor_material"/>
	</shape>

	<shape type="instance" id="ball_instance">
		<ref id="balls"/>
		<transform name="to_world">
			<translate x="0.6" y="0" z="0"/>
		</transform>
	</shape>

	<shape type="rectangle" id="lamp">
		<transform name="to_world">
			<rotate x="1" angle="90"/>
			<translate y="3" z="0"/>
		</transform>
		<ref id="white"/>
		<emitter type="area">
			<rgb name="radiance" value="4"/>
		</emitter>
	</shape>

	<bsdf type="twosided" id="floor_material">
		<ref id="checker_diffuse"/>
	</bsdf>

	<bsdf type="diffuse" id="checker_diffuse">
		<ref name="reflectance" id="checks"/>
	</bsdf>

	<texture type="checkerboard" id="checks">
		<rgb name="color0" value="0.8"/>
		<rgb name="color1" value="0.2"/>
		<transform name="to_uv">
			<scale value="6"/>
		</transform>
	</texture>

	<shape type="shapegroup" id="balls">
		<shape type="sphere">
			<point name="center" x="-0.6" y="0.5" z="0"/>
			<float name="radius" value="0.5"/>
			<ref id="white"/>
		</shape>
	</shape>

	<bsdf type="diffuse" id="white">
		<rgb name="reflectance" value="0.75"/>
	</bsdf>
</scene>
