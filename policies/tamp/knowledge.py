"""The TAMP policy's predefined object set, loaded from ``objects.yaml`` beside the domain.

The set is data so that it can be extended (a new object type) or tuned (grasp offsets per type)
by the evolution engine without code changes; every load is validated, and a bad file names the
field that is wrong.
"""

from __future__ import annotations

import copy
import re
from functools import lru_cache
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from core.errors import InvalidInput
from core.params import open_default_params
from core.paths import data_home
from core.versioned import VersionedDoc

OBJECTS_FILE = Path(__file__).with_name("objects.yaml")
_INSTANCE = re.compile(r"^(?P<type>[a-z][a-z0-9_]*?)_(?P<index>\d+)$")
LAY_ASPECT = 2.0  # an object at least this many footprint diameters tall can be laid in a cradle


class GraspModel(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    offset: tuple[float, float, float] = Field(
        description="grip-site target relative to the perceived body origin, metres: world frame, or the "
                    "object's frame (its perceived yaw) when align_to_object")
    yaw: float = Field(0.0, description="yaw of the top-down grasp (0 = fingers along world y), radians")
    align_to_object: bool = Field(False, description="turn `yaw` and `offset` with the object's perceived yaw (boxes)")
    turns: tuple[float, ...] = Field(
        (0.0,), description="rotations of the grasp about the object's z to try, in order (collision avoidance)")
    approach_height: float = Field(0.12, gt=0.0, description="pre-grasp height above the grasp point, m")
    lift_height: float = Field(0.15, gt=0.0, description="lift above the grasp point before transport, m")


class PlaceModel(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    rest_height: float = Field(description="body-origin height above the surface it rests on, m")
    spins: tuple[float, ...] = Field(
        (0.0,), description="turns of the held object about the vertical through its origin to try at the place, "
                            "in order, rad: a pan held by its 20 cm handle turns so the hand stays within reach")


class ObjectType(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    description: str = Field("", description="what the object is, for people")
    stackable: bool = Field(False, description="other objects may be placed on it")
    carrier: bool = Field(False, description="what rests in it travels with it (a pan): it may be picked up laden")
    load_spots: tuple[tuple[float, float], ...] = Field(
        (), description="carrier: where its contents are set side by side (xy in its frame, m), each with its long "
                        "axis along the carrier's x; a content is loaded at a free spot and may be moved between "
                        "spots to make room")
    support_height: float = Field(0.0, description="top of what it carries above its body origin, m")
    support_radius: float = Field(0.04, gt=0.0, description="xy radius for 'resting on it', m")
    footprint_radius: float = Field(0.04, gt=0.0, description="xy radius of the object as an obstacle, m")
    height: float = Field(0.05, gt=0.0, description="top of the object above its body origin, m")
    grasp: GraspModel | None = Field(
        None, description="how it is picked up; None: a support the planner places things on but never "
                          "picks up (wider than the hand)")
    place: PlaceModel

    @model_validator(mode="after")
    def _spots_need_a_carrier(self) -> ObjectType:
        if self.load_spots and not self.carrier:
            raise ValueError("load_spots are for a carrier (carrier: true)")
        return self

    @property
    def layable(self) -> bool:
        """Tall and slender (a bottle): it can be laid along a cradle, held near its top."""
        return self.grasp is not None and self.height >= LAY_ASPECT * 2.0 * self.footprint_radius


class Region(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    kind: Literal["surface", "receptacle", "cradle"] = Field(
        description="place-on target, place-in target, or a cradle: a tilted rest (a wine rack's shelf) a tall "
                    "object is laid along, not stood on")
    roomy: bool = Field(default=False, description="holds many objects at once (no 'clear' needed)")
    joint: str | None = Field(
        default=None, description="articulation joint (suffix after the fixture name) gating access")
    open_below: float | None = Field(
        default=None, description="the region is open when the joint value is below this")
    slide: tuple[float, float, float] | None = Field(
        default=None, description="interior displacement per unit of joint value, fixture frame (drawers)")
    front_height: float | None = Field(
        default=None, description="drawers: how high over the interior's floor the front's handle is (m), where a "
                                  "push meets it; with the slide and the fixture's body (its front face) it places "
                                  "the handle, and a drawer with it can be pushed shut")
    offset: tuple[float, float, float] = Field(description="region centre in the fixture frame; z = surface, m")
    half_size: tuple[float, float] = Field(description="region xy half extents, m")
    place_half_size: tuple[float, float] | None = Field(
        default=None, description="how far from the centre (region frame) an object's origin may be set and "
                                  "still count as in/on the region (the goal check's box); None: only the centre")
    lay_axis: tuple[float, float, float] | None = Field(
        default=None, description="cradle: the direction (fixture frame, unit) a laid object's axis points from "
                                  "its base toward its top; `offset` is then where the base is set")
    lay_bays: tuple[float, ...] = Field(
        default=(0.0,), description="cradle: offsets along the region's x (m) at which an object may be laid, in "
                                    "order of preference (a rack's centre post leaves a bay either side)")

    @model_validator(mode="after")
    def _cradle_has_axis(self) -> Region:
        if self.kind == "cradle":
            if self.lay_axis is None:
                raise ValueError("a cradle region needs lay_axis (the direction a laid object's axis points)")
            if abs(float(np.linalg.norm(self.lay_axis)) - 1.0) > 0.02 or self.lay_axis[2] <= 0.0:
                raise ValueError("lay_axis must be a unit vector pointing upward (z > 0)")
        return self


class HandModel(BaseModel):
    """The arm as obstacle footprints (see geometry.py), measured on LIBERO's Panda collision geoms."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    half_span: float = Field(0.09, gt=0.0, description="half the palm's length along the finger axis, m")
    half_width: float = Field(0.035, gt=0.0, description="half the palm's thickness across it, m")
    palm_bottom: float = Field(0.04, description="lowest point of the palm above the grip site, m")
    finger_reach: float = Field(0.062, gt=0.0, description="outer face of an open finger from the site, m")
    finger_half_width: float = Field(0.012, gt=0.0, description="half a finger's width across the axis, m")
    finger_bottom: float = Field(-0.008, description="fingertips relative to the grip site (below: <0), m")
    wrist_back: float = Field(0.11, ge=0.0, description="wrist links reach this far toward the base, m")
    wrist_front: float = Field(0.03, ge=0.0, description="and this far away from it, m")
    wrist_radius: float = Field(0.047, gt=0.0, description="radius of the wrist links, m")
    wrist_bottom: float = Field(0.15, description="lowest point of the wrist links above the site, m")
    base_xy: tuple[float, float] = Field((-0.66, 0.0), description="robot base in world xy, m")
    min_gap: float = Field(0.01, description="clearance from other objects a grasp must keep, m")
    unknown_radius: float = Field(0.04, gt=0.0, description="obstacle radius of objects outside the set, m")
    unknown_height: float = Field(0.30, gt=0.0, description="assumed height of objects outside the set, m")
    reach_x: tuple[float, float] = Field((-0.40, 0.05), description="world-x range of comfortable top-down reach, m")
    reach_y: float = Field(0.35, gt=0.0, description="|world y| limit of comfortable reach, m")
    reach_x_far: float = Field(
        0.06, description="world-x limit the arm still reaches (joint 4 stalls beyond): grasps out to here "
                          "are tried only when none within the comfortable reach is collision-free, m")
    drawer_wall: float = Field(0.055, gt=0.0, description="an open drawer's wall top above its region centre, m")
    drawer_wall_thickness: float = Field(0.008, gt=0.0, description="an open drawer's side and back walls, m")
    drawer_front_depth: float = Field(0.045, gt=0.0, description="an open drawer's front wall and handle, m")


class FixtureBody(BaseModel):
    """The solid part of a fixture (a cabinet's carcass) as an obstacle box, in the fixture frame."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    offset: tuple[float, float] = Field(description="box centre in the fixture frame (xy), m")
    half_size: tuple[float, float] = Field(description="box xy half extents, m")
    top: float = Field(gt=0.0, description="box top above the fixture origin, m")


class FixtureType(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    description: str = Field("", description="what it is, for people (evolved receptacles say where they came from)")
    regions: dict[str, Region] = Field(description="named regions of the fixture")
    body: FixtureBody | None = Field(None, description="the fixture's solid part as an obstacle (None: flat)")


class ObjectTable(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    version: int = Field(ge=1, description="bumped on every change of the set or its parameters")
    hand: HandModel = Field(
        default_factory=lambda: HandModel.model_validate({}), description="footprint of the hand for grasp choice"
    )
    objects: dict[str, ObjectType] = Field(description="movable object types with a grasp model")
    fixtures: dict[str, FixtureType] = Field(description="fixture types with place regions")

    def object_type(self, instance: str) -> str | None:
        """The known movable type of an instance name (``akita_black_bowl_1`` → ``akita_black_bowl``)."""
        t = instance_type(instance)
        return t if t in self.objects else None

    def fixture_type(self, instance: str) -> str | None:
        t = instance_type(instance)
        if instance in self.fixtures:  # fixtures named without an index (main_table)
            return instance
        return t if t in self.fixtures else None


def instance_type(instance: str) -> str:
    """``plate_1`` → ``plate``; names without an index are their own type."""
    m = _INSTANCE.match(instance)
    return m.group("type") if m else instance


def load_object_table(path: Path | str = OBJECTS_FILE) -> ObjectTable:
    """Read and validate an object table; InvalidInput names the file and the bad field."""
    p = Path(path)
    try:
        raw = yaml.safe_load(p.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise InvalidInput(f"cannot read TAMP object table {p}: {exc}", field="objects_file") from exc
    try:
        return ObjectTable.model_validate(raw)
    except ValidationError as exc:
        first = exc.errors(include_url=False)[0]
        loc = ".".join(str(x) for x in first["loc"]) or "(root)"
        raise InvalidInput(f"{p}: field {loc!r}: {first['msg']}", field=loc,
                           details={"file": str(p)}) from None


@lru_cache(maxsize=4)
def default_object_table() -> ObjectTable:
    return load_object_table(OBJECTS_FILE)


def overlay_path() -> Path:
    """Object types added by evolution (PDDLLM-like domain extension): a versioned overlay."""

    return data_home() / "tamp_overlay.json"


def apply_overlay(table: dict[str, Any], overlay: dict[str, Any]) -> dict[str, Any]:
    """The shipped table minus withdrawn types plus the added object and receptacle types (a shipped
    type is never replaced). ``withdrawn`` lists types taken out of the domain (a deliberately bad configuration, or
    a type found unsafe); an added type of the same name puts an evolved grasp model back."""
    out = copy.deepcopy(table)
    objects = out.setdefault("objects", {})
    for name in overlay.get("withdrawn") or []:
        objects.pop(name, None)
    for name, spec in (overlay.get("objects") or {}).items():
        objects.setdefault(name, {k: v for k, v in copy.deepcopy(spec).items() if k != "learned_from"})
    fixtures = out.setdefault("fixtures", {})
    for name, spec in (overlay.get("fixtures") or {}).items():  # receptacles of objects (a tray, a basket)
        fixtures.setdefault(name, {k: v for k, v in copy.deepcopy(spec).items() if k != "learned_from"})
    return out


def shipped_with(overlay: dict[str, Any]) -> ObjectTable:
    """The shipped table plus an overlay's added types (no parameter offsets): a table for measuring what
    a domain extension gives, without writing it to the data home."""
    return ObjectTable.model_validate(apply_overlay(yaml.safe_load(OBJECTS_FILE.read_text()), overlay))


def evolved_object_table(params: Any = None) -> ObjectTable:
    """What the TAMP policy knows now: objects.yaml + evolved object types + per-type grasp offsets
    from the parameter store (tamp.grasp_x_offset.<type>, tamp.grasp_z_offset.<type>, SIMPACT-like
    adaptation). With no evolution on disk this is exactly the shipped table."""

    raw = yaml.safe_load(OBJECTS_FILE.read_text())
    path = overlay_path()  # read even before the file exists: a type under validation is staged, not written
    raw = apply_overlay(raw, VersionedDoc(path, "tamp-overlay", {"objects": {}}).state)
    params = params if params is not None else open_default_params()
    for name, spec in raw.get("objects", {}).items():
        if not spec.get("grasp"):
            continue  # a support only: no grasp to offset
        offset = list(spec["grasp"]["offset"])
        offset[0] += float(params.get(f"tamp.grasp_x_offset.{name}"))
        offset[2] += float(params.get(f"tamp.grasp_z_offset.{name}"))
        spec["grasp"]["offset"] = offset
    try:
        return ObjectTable.model_validate(raw)
    except ValidationError as exc:
        first = exc.errors(include_url=False)[0]
        loc = ".".join(str(x) for x in first["loc"]) or "(root)"
        raise InvalidInput(f"evolved TAMP object table ({path}): field {loc!r}: {first['msg']}", field=loc) from None
