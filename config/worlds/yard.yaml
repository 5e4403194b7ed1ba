name: yard
description: >
  The default world of the full-stack demo: a fenced 75 m x 75 m yard around the paper's
  mission area ([-5, 45] m in x and y), with buildings, containers and light poles outside
  that area so that NDT has walls and corners to lock on to, and the free space inside left
  to the scenario's obstacles. Heights in metres; the lidar sits at 1.8 m.
cylinders:       # light poles and tanks
  - {x: -8.0, y: -8.0, radius: 0.15, height: 6.0}
  - {x: 20.0, y: -9.0, radius: 0.15, height: 6.0}
  - {x: 48.0, y: -8.0, radius: 0.15, height: 6.0}
  - {x: 49.0, y: 20.0, radius: 0.15, height: 6.0}
  - {x: 49.0, y: 49.0, radius: 0.15, height: 6.0}
  - {x: 20.0, y: 50.0, radius: 0.15, height: 6.0}
  - {x: -9.0, y: 49.0, radius: 0.15, height: 6.0}
  - {x: -9.0, y: 20.0, radius: 0.15, height: 6.0}
  - {x: 55.0, y: 35.0, radius: 2.0, height: 7.0}
  - {x: -12.0, y: 5.0, radius: 1.5, height: 5.0}
boxes:           # fence, buildings, containers
  - {x: 22.5, y: -15.0, yaw: 0.0, size: [75.0, 0.3, 2.5]}
  - {x: 22.5, y: 60.0, yaw: 0.0, size: [75.0, 0.3, 2.5]}
  - {x: -15.0, y: 22.5, yaw: 0.0, size: [0.3, 75.0, 2.5]}
  - {x: 60.0, y: 22.5, yaw: 0.0, size: [0.3, 75.0, 2.5]}
  - {x: 53.0, y: 8.0, yaw: 0.0, size: [8.0, 12.0, 6.0]}
  - {x: -10.0, y: 36.0, yaw: 0.0, size: [6.0, 10.0, 5.0]}
  - {x: 18.0, y: 55.0, yaw: 0.0, size: [14.0, 5.0, 4.0]}
  - {x: 52.0, y: 52.0, yaw: 0.6, size: [6.0, 6.0, 8.0]}
  - {x: 0.0, y: -11.0, yaw: 0.0, size: [12.0, 2.5, 2.6]}
  - {x: 35.0, y: -11.5, yaw: 0.2, size: [6.0, 2.5, 2.6]}
  - {x: -11.0, y: -11.0, yaw: 0.785, size: [3.0, 3.0, 3.0]}
