"""The plant's FMI variables, one row per array: the single source of ``models.plant``'s
inputs and outputs and of Rss6Plant.fmu's model description, C header and layout
(``fmus/plant/``). Plain data: any plant FMU of this role can build on it.

FMI 2.0 has units only on Real variables; Integer registers carry their unit in the
description.
"""

# (base name, causality, size, FMI type, unit per element or one unit, description);
# unit None for Integer. Value references: Real 1.., Integer 1001.., String 2001.., in order.
VARIABLES = [
    ("substeps", "parameter", 1, "Integer", None, "Exudyn steps per communication step [1]"),
    ("obstacle_kind", "parameter", 1, "Integer", None,
     "obstacle: 0 none, 1 plane, 2 sphere [1]"),
    ("obstacle_point", "parameter", 3, "Real", "m", "plane point or sphere centre in the base frame"),
    ("obstacle_normal", "parameter", 3, "Real", "1", "plane normal towards the free side, base frame"),
    ("obstacle_radius", "parameter", 1, "Real", "m", "sphere radius"),
    ("obstacle_stiffness", "parameter", 1, "Real", "N/m", "penalty contact stiffness"),
    ("obstacle_damping", "parameter", 1, "Real", "N.s/m", "penalty contact damping"),
    ("start_pose", "parameter", 6, "Real", ["m", "m", "m", "rad", "rad", "rad"],
     "platform pose at t = 0, [x, y, z, roll, pitch, yaw] in the base frame"),
    ("dxl_goal_position", "input", 6, "Integer", None,
     "servo goal position register [ticks, 0..4095]"),
    ("ext_force", "input", 3, "Real", "N", "external force on body ext_body, base frame"),
    ("ext_torque", "input", 3, "Real", "N.m", "external torque on body ext_body, base frame"),
    ("ext_body", "input", 1, "Integer", None,
     "body of the external wrench: 0 none, 1 platform, 2..7 cranks 1..6, 8..13 rods 1..6 [1]"),
    ("ext_point", "input", 3, "Real", "m", "point of the external force in the body frame"),
    ("dxl_present_position", "output", 6, "Integer", None, "servo present position register [ticks]"),
    ("dxl_present_speed", "output", 6, "Integer", None,
     "servo present speed register [0.114 rpm, bit 10 = negative servo sense]"),
    ("dxl_present_load", "output", 6, "Integer", None,
     "servo present load register [0.1 % of stall torque, bit 10 = negative servo sense]"),
    ("dxl_current", "output", 6, "Integer", None, "servo current register [4.5 mA, 2048 = zero]"),
    ("pose", "output", 6, "Real", ["m", "m", "m", "rad", "rad", "rad"],
     "true platform pose [x, y, z, roll, pitch, yaw], R = Rz Ry Rx"),
    ("twist", "output", 6, "Real", ["m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s"],
     "true platform origin velocity and angular velocity, base frame"),
    ("joint_angle", "output", 6, "Real", "rad", "true crank angle about -y_m"),
    ("joint_torque", "output", 6, "Real", "N.m",
     "true output-shaft torque the motor applies to its crank (about -y_m)"),
    ("motor_torque", "output", 6, "Real", "N.m",
     "torque per current times motor current (includes rotor inertia and friction)"),
    ("applied_wrench", "output", 6, "Real", ["N", "N", "N", "N.m", "N.m", "N.m"],
     "scenario force and torque as applied, base frame"),
    ("true_wrench", "output", 6, "Real", ["N", "N", "N", "N.m", "N.m", "N.m"],
     "scenario wrench plus contact force projected on the platform, [F; E^T m]"),
    ("contact_point", "output", 3, "Real", "m", "obstacle contact point in the base frame (0 if none)"),
    ("contact_force", "output", 3, "Real", "N", "obstacle contact force on the robot, base frame"),
    ("constraint_error", "output", 1, "Real", "m", "largest joint position mismatch"),
]
# String parameters (name, description); the binary holds up to STRING_CAPACITY - 1 bytes.
STRINGS = [
    ("robot_file", "robot parameter file (TOML); empty: the robot file inside the FMU"),
    ("robot_overrides", "overrides of the true robot: JSON object or 'key=value;...'"),
]
