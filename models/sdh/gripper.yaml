# quatgrasp gripper contract (see ../README.md).
# All poses are in the frame of `root_body` (the mounting flange); joint targets in radians.
name: sdh
mjcf: sdh.xml                # relative to this file
root_body: sdh_palm          # the flange; the simulator gives it a free joint and welds it to a mocap target
palm_normal: [0.0, 0.0, 1.0] # approach direction (out of the palm), flange frame
presets:
  # RobWork SchunkHand presets (see README.md). PAR: thumb folded away, fingers 2 and 3 face each other;
  # its close continues RobWork's open->close line 1.33x to (0.35, 0.50) so thin rims are held.
  par:
    tcp_site: tcp_par
    open:  {thumb_proximal: -1.571, thumb_distal: -1.571, knuckle: 1.571,
            finger2_proximal: -1.048, finger2_distal: 0.174, finger3_proximal: -1.048, finger3_distal: 0.174}
    close: {thumb_proximal: -1.571, thumb_distal: -1.571, knuckle: 1.571,
            finger2_proximal: 0.35, finger2_distal: 0.50, finger3_proximal: 0.35, finger3_distal: 0.50}
  # RobWork's narrower-opening PAR variant (open at (-0.296, 0.240)): pinches rims instead of wrapping
  # whole bowls, and closes in half the time. Same closing target and TCP as par.
  par_narrow:
    tcp_site: tcp_par
    open:  {thumb_proximal: -1.571, thumb_distal: -1.571, knuckle: 1.571,
            finger2_proximal: -0.296, finger2_distal: 0.240, finger3_proximal: -0.296, finger3_distal: 0.240}
    close: {thumb_proximal: -1.571, thumb_distal: -1.571, knuckle: 1.571,
            finger2_proximal: 0.35, finger2_distal: 0.50, finger3_proximal: 0.35, finger3_distal: 0.50}
  cyl:
    tcp_site: tcp_cyl
    open:  {thumb_proximal: -1.048, thumb_distal: 0.174, knuckle: 0.0,
            finger2_proximal: -1.048, finger2_distal: 0.174, finger3_proximal: -1.048, finger3_distal: 0.174}
    close: {thumb_proximal: 0.0, thumb_distal: 0.349, knuckle: 0.0,
            finger2_proximal: 0.0, finger2_distal: 0.349, finger3_proximal: 0.0, finger3_distal: 0.349}
  ball:
    tcp_site: tcp_ball
    open:  {thumb_proximal: -1.048, thumb_distal: 0.174, knuckle: 1.047,
            finger2_proximal: -1.048, finger2_distal: 0.174, finger3_proximal: -1.048, finger3_distal: 0.174}
    close: {thumb_proximal: 0.0, thumb_distal: 0.349, knuckle: 1.047,
            finger2_proximal: 0.0, finger2_distal: 0.349, finger3_proximal: 0.0, finger3_distal: 0.349}
