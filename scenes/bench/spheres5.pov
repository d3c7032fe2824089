// POV-Ray 3.7 twin of spheres5.ray (issue 6, docs/PERFORMANCE.md). Render without antialiasing:
//   povray +Ispheres5.pov +Ospheres5.png +W1920 +H1080 -D -A +WT2
// POV-Ray is left-handed: x is mirrored, which changes nothing about the work.
#version 3.7;
global_settings { assumed_gamma 1.0 max_trace_level 5 ambient_light rgb 1 }

camera {
	perspective
	location <0, 2.2, 8>
	look_at <0, 1, 0>
	right x * 16 / 9
	angle 72.7343  // horizontal; 45 degrees vertical at 16:9
}

light_source { <-5, 8, 6> color rgb 0.8 }
light_source { <6, 6, 2> color rgb 0.5 }

plane { y, 0
	pigment { checker color rgb 0.9 color rgb 0.16 scale 2 }
	finish { ambient 0.1 diffuse 1 }
}

// Glass.
sphere { <0.9, 1, 0.3>, 1
	pigment { rgbf <1, 1, 1, 0.9> }
	finish { ambient 0 diffuse 0.02 phong 0.8 phong_size 100 reflection 0.1 }
	interior { ior 1.5 }
}

// Mirror.
sphere { <-1.8, 1.2, -2>, 1.2
	pigment { rgb 0.05 }
	finish { ambient 0.05 diffuse 1 phong 0.9 phong_size 120 reflection 0.85 }
}

// Three Phong spheres.
sphere { <2.8, 0.6, -1.5>, 0.6 pigment { rgb <0.8, 0.15, 0.1> } finish { ambient 0.1 diffuse 1 phong 0.5 phong_size 40 } }
sphere { <-3, 0.7, 1.2>, 0.7 pigment { rgb <0.15, 0.7, 0.2> } finish { ambient 0.1 diffuse 1 phong 0.5 phong_size 40 } }
sphere { <0.2, 0.5, 2.9>, 0.5 pigment { rgb <0.15, 0.3, 0.85> } finish { ambient 0.1 diffuse 1 phong 0.5 phong_size 40 } }
