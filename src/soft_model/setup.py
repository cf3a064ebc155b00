"""ament_python package soft_model (built by colcon, or ``pip install -e`` for development)."""

from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "soft_model"
HERE = Path(__file__).resolve().parent


ROOT = HERE.parent.parent  # the workspace: config/ and launch/ of the whole stack live there


def _tree(folder: str) -> list[tuple[str, list[str]]]:
    """data_files entries installing ROOT/<folder> (recursively) to share/<pkg>/<folder>."""
    entries = []
    found = (ROOT / folder).rglob("*")
    for d in sorted({p.parent for p in found if p.is_file() and "__pycache__" not in p.parts}):
        files = sorted(str(Path("../..") / f.relative_to(ROOT)) for f in d.iterdir() if f.is_file())
        entries.append((f"share/{PACKAGE}/{d.relative_to(ROOT)}", files))
    return entries


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(where=str(HERE), exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        *_tree("config"),
        *_tree("launch"),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="Soft Manipulator Stack Maintainers",
    maintainer_email="maintainers@soft-manipulators.example.org",
    description="Soft-manipulator model core.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "plant = soft_model.ros.plant_node:main",
            "model_monitor = soft_model.ros.model_monitor_node:main",
            "state_publisher = soft_model.ros.state_publisher_node:main",
            "soft-sim = soft_model.tools.sim_cli:main",
            "soft-identify = soft_model.tools.identify_cli:main",
            "soft-diagnose = soft_model.tools.diagnose_cli:main",
            "soft-bag = soft_model.tools.bag_cli:main",
            "soft-bringup = soft_model.tools.bringup:main",
            "soft-make-bags = soft_model.tools.make_bags:main",
            "soft-characterize = soft_model.tools.characterize_cli:main",
            "soft-new-effect = soft_model.tools.new_effect_cli:main",
        ],
    },
)
