"""ament_python package tractor_trailer_nmpc (colcon on a ROS install, pip in a venv)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "tractor_trailer_nmpc"

setup(
    name=PACKAGE,
    version="0.1.0",
    # tt_common: the shared layer; nmpc_planner, perception: the algorithms and their nodes (ros/);
    # sim_bridge: the PyBullet simulator and its node; robot_state: the frame tree's node; evaluation: scenarios, launcher, benchmarks
    packages=find_packages(include=["tt_common", "tt_common.*", "nmpc_planner", "nmpc_planner.*", "perception",
                                    "perception.*", "sim_bridge", "sim_bridge.*", "robot_state", "robot_state.*",
                                    "evaluation", "evaluation.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml") + glob("config/*.rviz")),
        (f"share/{PACKAGE}/config/scenarios", glob("config/scenarios/*.yaml")),
        (f"share/{PACKAGE}/config/suites", glob("config/suites/*.yaml")),
        (f"share/{PACKAGE}/config/worlds", glob("config/worlds/*.yaml")),
        (f"share/{PACKAGE}/config/vehicles", glob("config/vehicles/*.yaml")),
        (f"share/{PACKAGE}/config/maps", glob("config/maps/*")),
        (f"share/{PACKAGE}/config/waypoints", glob("config/waypoints/*")),
        (f"share/{PACKAGE}/urdf", glob("urdf/*")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="tractor_trailer_nmpc maintainers",
    maintainer_email="maintainers@tractor-trailer-nmpc.invalid",
    description="Nonlinear MPC local planner for tractor-trailer vehicles, forward and in reverse",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "tt-headless = evaluation.cli:headless_main",
            "tt-paper = evaluation.cli:paper_main",
            "tt-bound = evaluation.cli:bound_main",
            "tt-urdf = tt_common.urdf_gen:urdf_main",
            "sim_bridge = sim_bridge.ros.sim_node:main",
            "perception = perception.ros.perception_node:main",
            "ndt_localizer = perception.ros.ndt_node:main",
            "nmpc_planner = nmpc_planner.ros.planner_node:main",
            "waypoint_loader = nmpc_planner.ros.waypoint_node:main",
            "lifecycle_manager = tt_common.ros.lifecycle_manager:main",
            "state_publisher = robot_state.ros.state_publisher_node:main",
            "tt-play = evaluation.player:main",
            "tt-record = evaluation.recorder:main",
            "tt-bringup = evaluation.bringup:bringup_main",
            "tt-bag-report = evaluation.bag_report:report_main",
            "tt-sim-bench = evaluation.sim_bench:main",
            "tt-bench = evaluation.solver_bench:main",
            "tt-fields = evaluation.fields:main",
            "tt-moving = evaluation.moving_table:main",
            "tt-transients = evaluation.transient_table:main",
            "tt-bench-scaling = evaluation.scaling_bench:main",
            "tt-bench-route = evaluation.route_bench:main",
            "tt-bench-step = evaluation.solver_bench:breakdown_main",
            "tt-bench-stack = evaluation.stack_bench:main",
            "tt-bench-start = evaluation.start_bench:main",
            "tt-batch = evaluation.batch:main",
            "tt-fault-relay = evaluation.fault_relay:main",
            "tt-ndt-mapping = evaluation.perception_eval:mapping_main",
            "tt-localization-eval = evaluation.perception_eval:localization_main",
            "tt-detection-eval = evaluation.perception_eval:detection_main",
        ],
    },
)
