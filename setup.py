"""ament_python package tractor_trailer_nmpc (colcon on a ROS install, pip in a venv)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "tractor_trailer_nmpc"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=["nmpc_planner", "nmpc_planner.*", "sim_bridge", "sim_bridge.*",
                                    "perception", "perception.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml") + glob("config/*.rviz")),
        (f"share/{PACKAGE}/config/scenarios", glob("config/scenarios/*.yaml")),
        (f"share/{PACKAGE}/config/worlds", glob("config/worlds/*.yaml")),
        (f"share/{PACKAGE}/config/maps", glob("config/maps/*")),
        (f"share/{PACKAGE}/config/waypoints", glob("config/waypoints/*")),
        (f"share/{PACKAGE}/urdf", glob("urdf/*")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="tractor_trailer_nmpc maintainers",
    maintainer_email="maintainers@tractor-trailer-nmpc.invalid",
    description="Nonlinear MPC local planner for tractor-trailer vehicles, forward and in reverse",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "tt-headless = nmpc_planner.cli:headless_main",
            "tt-paper = nmpc_planner.cli:paper_main",
            "tt-bound = nmpc_planner.cli:bound_main",
            "tt-urdf = sim_bridge.urdf_gen:urdf_main",
            "sim_bridge = sim_bridge.sim_node:main",
            "perception = perception.perception_node:main",
            "ndt_localizer = perception.ndt_node:main",
            "nmpc_planner = nmpc_planner.planner_node:main",
            "waypoint_loader = nmpc_planner.waypoint_node:main",
            "tt-record = sim_bridge.recorder:main",
            "tt-bringup = sim_bridge.bringup:bringup_main",
            "tt-bag-report = sim_bridge.bag_report:report_main",
            "tt-sim-bench = sim_bridge.bench:main",
            "tt-bench = nmpc_planner.bench:main",
            "tt-fields = nmpc_planner.fields:main",
            "tt-fault-relay = sim_bridge.fault_relay:main",
            "tt-ndt-mapping = perception.bench:mapping_main",
            "tt-localization-eval = perception.bench:localization_main",
            "tt-detection-eval = perception.bench:detection_main",
        ],
    },
)
