# One lockstep step on `step_command`: the efforts (one normalized effort in [-1, 1] per actuated joint, URDF
# order, as on joint_commands) and a sequence number the sim echoes in the StepInfo that answers it, so a
# client matches the reply to its command by `seq` alone.
uint64 seq
float64[] effort
