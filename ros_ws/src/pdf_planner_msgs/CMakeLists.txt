cmake_minimum_required(VERSION 3.8)
project(pdf_planner_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/GaussianMixture.msg"
  "msg/ObstacleDetection.msg"
  "msg/ObstacleMap.msg"
  "msg/HeadingCommand.msg"
  "msg/HeadingCommandBatch.msg"
  "msg/FleetState.msg"
  "msg/CollisionEvent.msg"
  "msg/CurrentModelInfo.msg"
  "srv/CurrentVelocity.srv"
  DEPENDENCIES builtin_interfaces
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
