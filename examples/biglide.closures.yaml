# Loop closure of biglide.urdf in the community format (Extended URDF sidecar).
# pkm.load("examples/biglide.urdf") finds this file by its name: X.closures.yaml beside X.urdf.
closed_loop:
- [tool, tip_2]      # frames of the URDF whose origins must coincide
type: [3d]           # '3d': a point closure (a revolute joint at the loop's apex)
name_mot: [rho1, rho2]   # the actuated joints, in the order forward() takes their values
