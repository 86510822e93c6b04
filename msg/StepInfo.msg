# What a step did, one message per command on `joint_commands` (lockstep) or per control period
# (realtime). An accepted step is stamped exactly like the joint_states and odom it published, so a
# client pairs them by header.stamp. A rejected command (wrong length, NaN, Inf, paused) gets a
# StepInfo too, with accepted false and the unchanged state's stamp, so a lockstep client never hangs.
# `status` says what happened to the command; `seq` echoes a step_command's sequence number.
uint8 STEPPED = 0             # applied: the step was taken
uint8 REJECTED = 1            # not applied: the command is invalid (length, NaN, Inf, too many steps)
uint8 IGNORED = 2             # not applied: valid, but the sim cannot step now (paused; step_command in realtime)
std_msgs/Header header
uint64 seq                    # the step_command this answers; 0 for joint_commands, timer steps and resets
uint8 status                  # STEPPED, REJECTED or IGNORED
bool accepted                 # status == STEPPED: false means nothing was applied, the state and clock did not change
string message                # why it was rejected, or what happened (clamped, diverged, reset); may be empty
uint64 episode                # the episode `observation` belongs to (counts resets since start, from 0)
uint32 episode_step           # steps taken in that episode: 0 right after a reset
float64 reward                # gym's swimmer reward of this step (0 if not accepted)
bool terminated               # the MDP reached a terminal state (never for the swimmer)
bool truncated                # the episode was cut: time limit (~max_episode_steps) or divergence
bool diverged                 # the physics blew up in this step (then truncated too)
bool reset                    # the node started a new episode after this step (terminated or truncated):
                              # joint_states, odom and `observation` show the new episode's first state
float64[] observation         # observation of the published state: the task's (forward: qpos[2:] then qvel),
                              # then with ~privileged_fluid the fluid's two features
float64[] final_observation   # terminated or truncated: the observation the episode ended in; else empty
