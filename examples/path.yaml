# A tool path description for `pkm-kinematics plan examples/path.yaml` (and pkm.planning.toolpath.from_description).
# Table frame T (y along the table's motion axis), lengths in m, angles in rad, feeds in m/s.
# A 1.6 m long slot along the table axis with round ends, then a circle of radius 0.1 m at its middle.
feed: 0.08                  # default feed of every item, m/s (4800 mm/min)
segments:
- line: [[0.05, -0.8], [0.05, 0.8]]
- arc: {center: [0.0, 0.8], radius: 0.05, start: 0.0, end: 3.141592653589793, ccw: true}
- line: [[-0.05, 0.8], [-0.05, -0.8]]
- arc: {center: [0.0, -0.8], radius: 0.05, start: 3.141592653589793, end: 6.283185307179586, ccw: true}
- line: [[0.05, -0.8], [0.1, 0.0]]
- circle: {center: [0.0, 0.0], radius: 0.1, start: 0.0}
  feed: 0.04                # this item only, m/s
