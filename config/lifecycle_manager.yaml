# lifecycle_manager --ros-args --params-file config/lifecycle_manager.yaml
/**:   # given to lifecycle_manager alone; keyed /** so that a later file (overrides:=) overrides what it sets
  ros__parameters:
    node_names: [ndt_localizer, perception, nmpc_planner]   # the managed nodes, in dependency order
    autostart: true          # bring them to active at start; false = leave them unconfigured
    service_timeout: 120.0   # the longest to wait for a node's lifecycle services (its process starting) [s]
    transition_timeout: 60.0 # the longest one transition may take (the planner's configure builds its NLP) [s]
