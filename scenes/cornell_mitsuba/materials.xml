<?xml version="1.0" encoding="utf-8"?>
<!-- The box's BSDFs, included by scene.xml (Mitsuba 0.6 spelling). -->
<scene version="0.6.0">
	<bsdf type="twosided" id="white">
		<bsdf type="diffuse">
			<rgb name="reflectance" value="0.725, 0.71, 0.68"/>
		</bsdf>
	</bsdf>
	<bsdf type="twosided" id="red">
		<bsdf type="diffuse">
			<rgb name="reflectance" value="0.63, 0.065, 0.05"/>
		</bsdf>
	</bsdf>
	<bsdf type="twosided" id="green">
		<bsdf type="diffuse">
			<rgb name="reflectance" value="0.14, 0.45, 0.091"/>
		</bsdf>
	</bsdf>
	<bsdf type="twosided" id="black">
		<bsdf type="diffuse">
			<rgb name="reflectance" value="0"/>
		</bsdf>
	</bsdf>
</scene>
