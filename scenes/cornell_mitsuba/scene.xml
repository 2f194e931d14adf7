<?xml version="1.0" encoding="utf-8"?>
<!-- The Cornell box of scenes/cornell_bitterli as a Mitsuba 0.6 scene (see scenes/README.md):
     walls and light as rectangles placed by transforms, the two blocks as the PLY meshes of
     scenes/cornell_pbrt, the BSDFs in an included file. -->
<scene version="0.6.0">
	<default name="spp" value="4"/>
	<default name="res" value="256"/>

	<integrator type="path">
		<!-- Path segments from the camera: 6 = four bounces of light after direct. -->
		<integer name="maxDepth" value="6"/>
	</integrator>

	<sensor type="perspective">
		<float name="fov" value="19.5"/>
		<string name="fovAxis" value="smaller"/>
		<transform name="toWorld">
			<lookat origin="0, 1, 6.8" target="0, 1, 0" up="0, 1, 0"/>
		</transform>
		<sampler type="independent">
			<integer name="sampleCount" value="$spp"/>
		</sampler>
		<film type="hdrfilm">
			<integer name="width" value="$res"/>
			<integer name="height" value="$res"/>
			<rfilter type="box"/>
		</film>
	</sensor>

	<include filename="materials.xml"/>

	<!-- Floor (y = 0), ceiling (y = 2), back wall (z = -1). -->
	<shape type="rectangle">
		<transform name="toWorld">
			<rotate x="1" angle="-90"/>
		</transform>
		<ref id="white"/>
	</shape>
	<shape type="rectangle">
		<transform name="toWorld">
			<rotate x="1" angle="90"/>
			<translate y="2"/>
		</transform>
		<ref id="white"/>
	</shape>
	<shape type="rectangle">
		<transform name="toWorld">
			<translate x="0" y="1" z="-1"/>
		</transform>
		<ref id="white"/>
	</shape>
	<!-- Red wall at x = -1, green wall at x = 1. -->
	<shape type="rectangle">
		<transform name="toWorld">
			<rotate y="1" angle="90"/>
			<translate x="-1" y="1"/>
		</transform>
		<ref id="red"/>
	</shape>
	<shape type="rectangle">
		<transform name="toWorld">
			<rotate y="1" angle="-90"/>
			<translate x="1" y="1"/>
		</transform>
		<ref id="green"/>
	</shape>
	<shape type="ply">
		<string name="filename" value="../cornell_pbrt/short_box.ply"/>
		<ref id="white"/>
	</shape>
	<shape type="ply">
		<string name="filename" value="../cornell_pbrt/tall_box.ply"/>
		<ref id="white"/>
	</shape>

	<!-- The light, 0.47 x 0.38 at y = 1.98, facing down. -->
	<shape type="rectangle">
		<transform name="toWorld">
			<scale x="0.235" y="0.19"/>
			<rotate x="1" angle="90"/>
			<translate x="-0.005" y="1.98" z="-0.03"/>
		</transform>
		<ref id="black"/>
		<emitter type="area">
			<rgb name="radiance" value="17, 12, 4"/>
		</emitter>
	</shape>
</scene>
