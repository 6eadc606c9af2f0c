"""The simulated camera: a render engine and an RgbdSensor with the vision intrinsics.

The render engine (:func:`add_renderer`) is Drake's RenderEngineVtk by default, headless;
``engine="gl"`` (a scenario's truth.renderer) is RenderEngineGl, faster on the CPU but
needing an X display (:func:`check_renderer`). Both get the same lights and clear colour.

Pixel convention (:mod:`ivs_drake.core.features`): the Drake CameraInfo is built with the
vision model's K unchanged (fx, fy, cx, cy passed explicitly; never the fov constructor,
which puts the principal point at W/2 - 0.5). A point at K X / Z then has its rendered
centroid at K X / Z in the vision convention (pixel centre = index + 0.5).

Lighting (measured with RenderEngineVtk: the default headlight leaves tilted marks grey):
one directional light along the camera's optical axis plus one fixed in the world, and a dark clear colour, so that white marks render near 255 and the
dark plates and background far below any mark threshold. These are model settings of the
simulated camera (keyword arguments with documented defaults), not tunables of the method.

The sensor renders lazily: an image is computed only when its output port is evaluated
(RgbdSensor, not RgbdSensorAsync; no LCM publisher). The sampling rate is set by whoever
reads the images (e.g. :class:`ivs_drake.drake.systems.feature_extractor.FeatureExtractor`).
"""

from __future__ import annotations

import os

import numpy as np
from pydrake.geometry import (
    ClippingRange,
    ColorRenderCamera,
    DepthRange,
    DepthRenderCamera,
    FrameId,
    LightParameter,
    MakeRenderEngineGl,
    MakeRenderEngineVtk,
    RenderCameraCore,
    RenderEngineGlParams,
    RenderEngineVtkParams,
    Rgba,
)
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import CameraInfo, RgbdSensor

from ..core.camera import Intrinsics
from ..scenario import Scenario
from ..scenario.choices import RENDERERS, check_option
from .arm import add_arm, camera_frame
from .target import add_target
from .transforms import as_rigid_transform
from .workcell import add_workcell

#: Name of the render engine added by :func:`add_renderer`.
RENDERER_NAME = "ivs_renderer"
#: Background (clear) colour, RGB in [0, 1]: dark, below any mark threshold.
CLEAR_COLOR = (0.02, 0.02, 0.02)
#: Intensity of the directional light travelling along the camera's +z (optical axis).
#: Rendered grey = 255 * diffuse * sum(intensity * incidence cosine), clipped: white marks
#: saturate (255) where the cosine >= 0.67 and stay >= 200 down to 0.52; the plates
#: (diffuse 0.1) stay <= 255 * 0.1 * (1.5 + 0.5) = 51 even with both lights full on them.
CAMERA_LIGHT_INTENSITY = 1.5
#: Direction of travel (in W) and intensity of the light fixed in the world (set the
#: direction for the diagram's layout: the default shines downwards).
WORLD_LIGHT_DIRECTION_W = (0.0, 0.0, -1.0)
WORLD_LIGHT_INTENSITY = 0.5
#: Clipping range of the render camera (metres).
NEAR_M, FAR_M = 0.01, 10.0


def renderer_params(
    *,
    clear_color=CLEAR_COLOR,
    camera_light_intensity: float = CAMERA_LIGHT_INTENSITY,
    world_light_direction_W=WORLD_LIGHT_DIRECTION_W,
    world_light_intensity: float = WORLD_LIGHT_INTENSITY,
) -> RenderEngineVtkParams:
    """RenderEngineVtkParams: dark clear colour, a camera light and a world light."""
    lights = [LightParameter(type="directional", frame="camera", direction=[0.0, 0.0, 1.0],
                             intensity=float(camera_light_intensity))]
    if world_light_intensity > 0:
        lights.append(LightParameter(type="directional", frame="world",
                                     direction=np.asarray(world_light_direction_W, float),
                                     intensity=float(world_light_intensity)))
    return RenderEngineVtkParams(default_clear_color=np.asarray(clear_color, float),
                                 lights=lights)


def check_renderer(engine: str) -> str:
    """``engine`` when it is one of RENDERERS and this process can use it, else ValueError
    saying why: "gl" needs an X display, named by the DISPLAY variable, which it opens here
    (a first RenderEngineGl costs about 0.1 s; Drake then keeps the display open)."""
    if check_option("renderer", engine, RENDERERS) == "gl":
        _make_gl_engine(RenderEngineGlParams())
    return engine


def _make_gl_engine(params: RenderEngineGlParams):
    """MakeRenderEngineGl(params); ValueError when DISPLAY is not set or it cannot open
    the X display DISPLAY names."""
    if not os.environ.get("DISPLAY"):
        raise ValueError(f"renderer 'gl' needs an X display and DISPLAY is not set{_GL_HELP}")
    try:
        return MakeRenderEngineGl(params)
    except RuntimeError as error:  # e.g. DISPLAY names no running X server
        why = str(error).splitlines()[0]
        raise ValueError(f"renderer 'gl' could not start: {why}{_GL_HELP}") from None


_GL_HELP = (" (on a headless machine start a virtual one, e.g. `Xvfb :99 &` then "
            "`export DISPLAY=:99`; or use the renderer 'vtk')")


def add_renderer(scene_graph, name: str = RENDERER_NAME, *, engine: str = "vtk",
                 **params) -> str:
    """Add a render engine named ``name`` to ``scene_graph`` unless it has one: ``engine``
    "vtk" (RenderEngineVtk, headless) or "gl" (RenderEngineGl, :func:`check_renderer`).

    ``params`` go to :func:`renderer_params` (the same lights and clear colour for both
    engines); they are ignored when the renderer exists. Returns ``name``. ValueError when
    the engine is unknown or cannot start (no X display for "gl").
    """
    if scene_graph.HasRenderer(name):
        return name
    vtk = renderer_params(**params)
    if check_option("renderer", engine, RENDERERS) == "vtk":
        scene_graph.AddRenderer(name, MakeRenderEngineVtk(vtk))
    else:
        scene_graph.AddRenderer(name, _make_gl_engine(RenderEngineGlParams(
            default_clear_color=Rgba(*vtk.default_clear_color, 1.0), lights=vtk.lights)))
    return name


def camera_info(intrinsics: Intrinsics) -> CameraInfo:
    """Drake CameraInfo with the vision intrinsics' K unchanged (module docstring)."""
    if intrinsics.skew != 0.0:
        raise ValueError(f"intrinsics.skew must be 0 (Drake cameras have no skew), "
                         f"got {intrinsics.skew}")
    return CameraInfo(int(intrinsics.width), int(intrinsics.height), intrinsics.fx,
                      intrinsics.fy, intrinsics.cx, intrinsics.cy)


def add_camera(
    builder,
    scene_graph,
    plant,
    parent_frame,
    intrinsics: Intrinsics,
    *,
    X_PC=None,
    renderer_name: str = RENDERER_NAME,
    near_m: float = NEAR_M,
    far_m: float = FAR_M,
    name: str = "camera",
    **renderer_kwargs,
) -> RgbdSensor:
    """Add an RgbdSensor whose camera frame C is ``parent_frame`` (optical convention).

    Args:
        builder: the DiagramBuilder holding ``scene_graph``.
        scene_graph: gets the renderer (:func:`add_renderer`, with ``renderer_kwargs``:
            engine, clear_color, camera_light_intensity, world_light_direction_W,
            world_light_intensity) if it has none named ``renderer_name``.
        plant: the MultibodyPlant owning ``parent_frame`` (None if it is a FrameId).
        parent_frame: a multibody Frame (e.g. :func:`ivs_drake.drake.arm.camera_frame`:
            camera_link, +z optical axis, +x image right, +y image down), or a SceneGraph
            FrameId (e.g. ``scene_graph.world_frame_id()`` for a fixed camera).
        intrinsics: the vision model (skew must be 0); fixes the image size.
        X_PC: pose of C in ``parent_frame`` (identity if None: camera_link already has the
            optical convention). For a fixed camera on the world frame, X_WC.
        near_m, far_m: clipping range (metres); the depth range is the same.
        name: the system's name in the diagram.

    Returns:
        The sensor; query input connected to the scene graph. Its ports
        ``color_image_output_port()`` (ImageRgba8U) and ``label_image_output_port()``
        (ImageLabel16I) render only when evaluated.
    """
    if not 0 < near_m < far_m:
        raise ValueError(f"need 0 < near_m < far_m, got near_m={near_m}, far_m={far_m}")
    X_PC = RigidTransform() if X_PC is None else as_rigid_transform(X_PC, "X_PC")
    if isinstance(parent_frame, FrameId):
        parent_id = parent_frame
    else:
        if plant is None:
            raise ValueError("plant is needed when parent_frame is a multibody Frame")
        parent_id = plant.GetBodyFrameIdOrThrow(parent_frame.body().index())
        X_PC = parent_frame.GetFixedPoseInBodyFrame() @ X_PC
    add_renderer(scene_graph, renderer_name, **renderer_kwargs)
    core = RenderCameraCore(renderer_name, camera_info(intrinsics),
                            ClippingRange(near_m, far_m), RigidTransform())
    sensor = RgbdSensor(parent_id, X_PC, ColorRenderCamera(core, False),
                        DepthRenderCamera(core, DepthRange(near_m, far_m)))
    sensor.set_name(name)
    builder.AddSystem(sensor)
    builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
    return sensor


def render_images(sensor: RgbdSensor, root_context) -> tuple[np.ndarray, np.ndarray]:
    """Render (copies of) the colour image (H, W, 4) uint8 RGBA and the label image
    (H, W) int16 of ``sensor`` in the diagram context ``root_context``."""
    context = sensor.GetMyContextFromRoot(root_context)
    rgba = sensor.color_image_output_port().Eval(context).data.copy()
    label = sensor.label_image_output_port().Eval(context).data[:, :, 0].copy()
    return rgba, label


class SceneCamera:
    """The target, the workcell (and the arm) with one camera, in a diagram of its own,
    rendered on demand.

    Teaching by showing: s* is taken from the image rendered at the desired pose, and the
    first image before planning; one scene serves both (one renderer). With
    ``X_WBase`` the arm is in the scene (its base there) and the camera is camera_link
    (``X_PC``: the camera's pose in it, e.g. a mount error; the arm's links render too); with
    ``X_WC`` instead, a free camera fixed at X_WC, no arm.

    Args:
        scenario: the target and camera intrinsics.
        X_WT: pose of the target frame T in the world.
        extra_geometry: optional callable(plant) registering more geometry before Finalize
            (e.g. an occluder for tests).
        intrinsics: the camera's intrinsics (default: the scenario's camera section).
        camera_kwargs: passed to :func:`add_camera` (X_PC, near_m, far_m, lights...).
    """

    def __init__(self, scenario: Scenario, X_WT, *, X_WBase=None, X_WC=None,
                 intrinsics: Intrinsics | None = None, mark_label_base: int = 100,
                 extra_geometry=None, **camera_kwargs):
        if (X_WBase is None) == (X_WC is None):
            raise ValueError("give exactly one of X_WBase (the arm's base) or X_WC (a free "
                             "camera)")
        builder = DiagramBuilder()
        self._plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
        self._arm = add_arm(self._plant, X_WBase) if X_WBase is not None else None
        add_target(self._plant, scenario, X_WT, mark_label_base)
        add_workcell(self._plant, scenario.workcell)
        if extra_geometry is not None:
            extra_geometry(self._plant)
        self._plant.Finalize()
        intrinsics = scenario.camera.intrinsics() if intrinsics is None else intrinsics
        if self._arm is not None:
            self._sensor = add_camera(builder, scene_graph, self._plant,
                                      camera_frame(self._plant, self._arm), intrinsics,
                                      **camera_kwargs)
        else:
            self._sensor = add_camera(builder, scene_graph, None, scene_graph.world_frame_id(),
                                      intrinsics, X_PC=X_WC, **camera_kwargs)
        self._diagram = builder.Build()
        self._context = self._diagram.CreateDefaultContext()

    def render(self, q=None) -> tuple[np.ndarray, np.ndarray]:
        """Colour (H, W, 4) and label (H, W) images, the arm at the joints q (6,) (None
        for a free camera)."""
        self._pose(q)
        return render_images(self._sensor, self._context)

    def render_color(self, q=None) -> np.ndarray:
        """The colour image (H, W, 4) alone (as :meth:`render`): the label image's render
        pipeline is then never made (about 16 MB of the renderer's)."""
        self._pose(q)
        context = self._sensor.GetMyContextFromRoot(self._context)
        return self._sensor.color_image_output_port().Eval(context).data.copy()

    def _pose(self, q) -> None:
        """Put the arm at the joints q (6,); ValueError unless q is given exactly when the
        arm is in the scene, finite, of its shape."""
        if (q is None) != (self._arm is None):
            raise ValueError("q (the arm's joints) is needed exactly when the arm is in the "
                             "scene")
        if q is not None:
            n = self._plant.num_positions(self._arm)
            q = np.asarray(q, dtype=float)
            if q.shape != (n,) or not np.all(np.isfinite(q)):
                raise ValueError(f"q must be finite with shape ({n},), got {q.shape}")
            self._plant.SetPositions(self._plant.GetMyMutableContextFromRoot(self._context),
                                     self._arm, q)


def render_scene(scenario: Scenario, X_WT, *, q=None, X_WBase=None, X_WC=None,
                 **options) -> tuple[np.ndarray, np.ndarray]:
    """Render the target once (a :class:`SceneCamera` of its own): colour (H, W, 4) and
    label (H, W). Give either ``q`` (the arm, its base at ``X_WBase`` (identity if None),
    at joint positions q (6,)) or ``X_WC`` (a free camera fixed at X_WC, no arm); the
    other options are SceneCamera's."""
    if (q is None) == (X_WC is None):
        raise ValueError("give exactly one of q (arm configuration) or X_WC (free camera)")
    if q is not None:
        X_WBase = RigidTransform() if X_WBase is None else X_WBase
        return SceneCamera(scenario, X_WT, X_WBase=X_WBase, **options).render(q)
    return SceneCamera(scenario, X_WT, X_WC=X_WC, **options).render()
