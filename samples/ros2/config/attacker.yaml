# ROS 2 parameters of the attacker node:
#   ros2 run <package> attacker --ros-args --params-file config/attacker.yaml
# srtr binds the machine's parameters to these values ([deploy] in
# ../srtr.toml): they must equal the constants in ../attacker.rsm.
attacker:
  ros__parameters:
    kick:
      aim_margin: 0.06283185307179587  # aimMargin = pi / 50: largest aim error (rad) at which it kicks
      max_dist: 80.0                   # maxDist: farthest ball at which it kicks
      timeout: 2.0                     # kickTimeout (s)
    # viewAng = pi / 6 (rad): with max_dist, it bounds the ball's sideways offset.
    viewAng: 0.5235987755982988
    # Not a parameter of the machine: srtr leaves it alone.
    use_sim_time: false
