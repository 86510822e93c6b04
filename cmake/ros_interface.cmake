# ROS messages and services of snake_rl (msg/, srv/). Included before catkin_package(), as catkin requires.
# The lists are explicit (not globbed) because scripts and the policy node depend on these exact names.
add_message_files(
  DIRECTORY msg
  FILES
  StepInfo.msg
  StepCommand.msg
  TrainingStatus.msg
  EpisodeStats.msg
)
add_service_files(
  DIRECTORY srv
  FILES
  Step.srv
  Reset.srv
  GetInfo.srv
  SetFluid.srv
  StartTraining.srv
  Evaluate.srv
  SaveCheckpoint.srv
  LoadCheckpoint.srv
  GetStatus.srv
  SaveState.srv
  LoadState.srv
)
generate_messages(DEPENDENCIES std_msgs sensor_msgs nav_msgs geometry_msgs)
