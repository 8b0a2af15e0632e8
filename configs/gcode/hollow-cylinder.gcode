; hollow cylinder
; written by experiments/make_gcode.py: radius 250 mm, 3 layers of 10 mm, F3000 mm/min
M140 S0 ; no heated bed: concrete (a slicer's header keeps these lines)
M104 S0
M106 S0
G21 ; millimetres
G90 ; absolute positions
M82 ; absolute E (none given: the pump's rate sets the flow)
G28 ; home: the nozzle at the origin

G0 X250.000 Y0 F3000 ; to the circle
;LAYER:0
G0 Z10.000
G3 X-250.000 Y0 I-250.000 J0
G3 X250.000 Y0 I250.000 J0
;LAYER:1
G0 Z20.000
G2 X-250.000 Y0 I-250.000 J0
G2 X250.000 Y0 I250.000 J0
;LAYER:2
G0 Z30.000
G3 X-250.000 Y0 I-250.000 J0
G3 X250.000 Y0 I250.000 J0
G0 Z40.000 ; lift off the last layer
M107
M84 ; motors off
