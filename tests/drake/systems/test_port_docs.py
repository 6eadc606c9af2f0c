"""Every LeafSystem of the package lives in ivs_drake.drake.systems, and its docstring's
``pydrake_system`` block names the ports the built system declares, in their order.

Ground truth: the ports Drake reports for each system built here (get_input_port(i),
get_output_port(i)), never the docstring parser's own reading of the source.
"""

import importlib
import inspect
import pkgutil
import textwrap

import pytest
import yaml
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder, LeafSystem

import ivs_drake
from ivs_drake.drake import systems
from ivs_drake.drake.arm import add_arm, camera_frame
from ivs_drake.drake.task_setup import exact_camera
from ivs_drake.servo.task import servo_law


def _pydrake_system_block(cls) -> dict:
    """The YAML of the ``.. pydrake_system::`` block of cls's docstring."""
    doc = inspect.getdoc(cls)
    assert ".. pydrake_system::" in doc, f"{cls.__name__} has no pydrake_system block"
    lines = doc.split(".. pydrake_system::", 1)[1].splitlines()[1:]
    block = []
    for line in lines:
        if line.strip() and not line.startswith("    "):
            break
        block.append(line)
    return yaml.safe_load(textwrap.dedent("\n".join(block)))


@pytest.fixture(scope="module")
def built(paper):
    """One instance of each system, built from the paper scenario."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    model = add_arm(plant, RigidTransform(paper.robot.X_WBase.X()))
    plant.Finalize()
    frame_C = camera_frame(plant, model)
    r, n = paper.robot, len(paper.mark_ids())
    params = systems.JointCommandParams(r.damping, r.sigma_threshold, r.joint_limit_margin_rad,
                                        paper.camera.period_s)
    law = servo_law(paper, "planned", paper.desired_image(), [1.0] * n)
    return [
        systems.AbstractLogger(RigidTransform(), paper.camera.period_s),
        systems.ClearanceMonitor(plant, [model]),
        systems.FeatureExtractor(paper.initial_image(), period_s=paper.camera.period_s),
        systems.IbvsController(law, plant, frame_C, params),
        systems.IdealCamera(exact_camera(paper), plant, frame_C, paper.robot.X_WT.X(),
                            period_s=paper.camera.period_s),
        systems.ImageTrajectorySource(paper.desired_image()),
        systems.LabelVisibility(n),
    ]


def test_each_system_of_the_package_is_built_here(built):
    exported = {obj for obj in vars(systems).values()
                if inspect.isclass(obj) and issubclass(obj, LeafSystem)}
    assert {type(system) for system in built} == exported


def test_every_leaf_system_lives_in_the_systems_package():
    elsewhere = []
    for info in pkgutil.walk_packages(ivs_drake.__path__, "ivs_drake."):
        if info.name == "ivs_drake.__main__":  # runs the command line when imported
            continue
        module = importlib.import_module(info.name)
        for name, obj in vars(module).items():
            if (inspect.isclass(obj) and issubclass(obj, LeafSystem)
                    and obj.__module__ == module.__name__
                    and not module.__name__.startswith("ivs_drake.drake.systems.")):
                elsewhere.append(f"{module.__name__}.{name}")
    assert elsewhere == []


def test_the_docstring_ports_are_the_declared_ports(built):
    for system in built:
        block = _pydrake_system_block(type(system))
        assert block["name"] == type(system).__name__
        inputs = [system.get_input_port(i).get_name() for i in range(system.num_input_ports())]
        outputs = [system.get_output_port(i).get_name()
                   for i in range(system.num_output_ports())]
        assert block.get("input_ports", []) == inputs, block["name"]
        assert block.get("output_ports", []) == outputs, block["name"]
        doc = inspect.getdoc(type(system))
        for port in inputs + outputs:  # and each port is described after the block
            assert f"``{port}``" in doc, f"{block['name']}: port {port} is not described"
