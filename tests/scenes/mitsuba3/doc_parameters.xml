<scene version="3.0.0">
	<!-- Written the way Mitsuba 3's documentation scenes are: $spp, $resx
	     and $resy have no <default>; the command line gives them
	     (mitsuba -D spp=4 -D resx=24 -D resy=16 doc_parameters.xml). -->
	<integrator type="path">
		<integer name="max_depth" value="3"/>
	</integrator>

	<sensor type="perspective" id="Camera-camera">
		<float name="fov" value="40"/>
		<transform name="to_world">
			<lookat origin="0, 1, 4" target="0, 0.5, 0" up="0, 1, 0"/>
		</transform>

		<sampler type="independent">
			<integer name="sample_count" value="$spp"/>
		</sampler>

		<film type="hdrfilm" id="film">
			<integer name="width" value="$resx"/>
			<integer name="height" value="$resy"/>
			<string name="pixel_format" value="rgb"/>
			<rfilter type="box"/>
		</film>
	</sensor>

	<shape type="sphere" id="ball">
		<point name="center" x="0" y="0.5" z="0"/>
		<float name="radius" value="0.5"/>
		<bsdf type="diffuse">
			<rgb name="reflectance" value="0.7, 0.2, 0.1"/>
		</bsdf>
	</shape>

	<emitter type="constant" id="sky">
		<rgb name="radiance" value="1.0"/>
	</emitter>
</scene>
