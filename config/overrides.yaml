# Applied last to every node by the launch files (overrides:=my_tuning.yaml replaces this file).
# Put your vehicle's or site's values here, e.g.
#   nmpc_planner:
#     ros__parameters:
#       planner:
#         speed_max: 1.0
/**:
  ros__parameters: {}
