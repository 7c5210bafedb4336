; LinuxCNC-style output, mm, two circles and a slot
G21 G17 G90 G94 G54
G40 G49 G80
T3 M6
S10000 M4
M7
G0 X50 Y0 Z10
G1 Z-2 F200
G3 I-50 J0 F1800         ; full circle, radius 50 mm
G0 Z5
G0 X-50 Y-150
G1 Z-2 F200
G1 X50 F2400
G3 X50 Y-50 R50          ; half circle, CCW around (50, -100)
G1 X-50
G3 X-50 Y-150 R50
G0 Z10
M5 M9
M2
