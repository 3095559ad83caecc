# A simple one-DOF parallel-jaw gripper: proves the gripper contract (see ../README.md).
name: parallel_jaw
mjcf: parallel_jaw.xml
root_body: jaw_base
palm_normal: [0.0, 0.0, 1.0]
presets:
  # one actuator; the second jaw follows by a joint equality. Close is 5 mm beyond the jaws meeting.
  par:
    tcp_site: tcp
    open:  {jaw: 0.0}
    close: {jaw: 0.05}
