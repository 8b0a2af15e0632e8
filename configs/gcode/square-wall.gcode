; square wall
; written by experiments/make_gcode.py: 300 mm side, 3 layers of 10 mm, F3000 mm/min
M140 S0 ; no heated bed: concrete (a slicer's header keeps these lines)
M104 S0
M106 S0
G21 ; millimetres
G90 ; absolute positions
M82 ; absolute E (none given: the pump's rate sets the flow)
G28 ; home: the nozzle at the origin

G0 X-150.000 Y-150.000 F3000 ; to the first corner
;LAYER:0
G0 Z10.000
G1 X150.000 Y-150.000
G1 X150.000 Y150.000
G1 X-150.000 Y150.000
G1 X-150.000 Y-150.000
;LAYER:1
G0 Z20.000
G1 X150.000 Y-150.000
G1 X150.000 Y150.000
G1 X-150.000 Y150.000
G1 X-150.000 Y-150.000
;LAYER:2
G0 Z30.000
G1 X150.000 Y-150.000
G1 X150.000 Y150.000
G1 X-150.000 Y150.000
G1 X-150.000 Y-150.000
G0 Z40.000 ; lift off the last layer
M107
M84 ; motors off
