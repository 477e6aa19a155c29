"""Campaign configuration (run_campaign CONFIG.yaml): what to sweep, checked before anything runs.

A campaign is image pairs x trajectories x noise settings x instances x repetitions. Pairs come
from synthetic orchards the campaign generates (`orchards`, then `{orchard, map, tracking}`
snapshot indices) or from your own images (`{name, map_image, tracking_image, resolution}`;
resolution may be left out for a GeoTIFF map image, whose georeference gives it).
Every key is checked: an unknown one, a missing file or a bad value is refused with the key's
path (`pairs[2].tracking`) before any run starts.
"""
import dataclasses
import math
import os
import re
from dataclasses import dataclass, field
from typing import Dict, List, Optional

import yaml

from canopy_mcl.experiments.camera_flight import CAMERAS, DEFAULT_CAMERA
from canopy_mcl.experiments.scene import INSTANCES
from canopy_mcl.experiments.noise import NoiseModel
from canopy_mcl.synthetic.layout import OrchardSpec
from canopy_mcl.experiments.trajectories import TRAJECTORIES
from canopy_mcl.perception.imagery import ImageError, file_resolution


class CampaignError(ValueError):
    """A campaign config that cannot run: the message names the key or the file."""


@dataclass
class Orchard:
    name: str
    seed: int = 1
    snapshots: int = 4
    spec: Dict = field(default_factory=dict)     # OrchardSpec fields


@dataclass
class Pair:
    name: str
    orchard: Optional[str] = None                # synthetic: orchard name and snapshot indices
    map: int = 0
    tracking: int = 1
    map_image: Optional[str] = None              # or your own images
    tracking_image: Optional[str] = None
    resolution: Optional[float] = None
    registration: str = "auto"                   # auto (features + RANSAC) or none (already aligned)
    tracking_light: str = "same"                 # same, or other: the tracking image under other light


@dataclass
class Noise:
    name: str
    model: NoiseModel


@dataclass
class Campaign:
    name: str
    orchards: List[Orchard]
    pairs: List[Pair]
    trajectories: List[str]
    noise: List[Noise]
    instances: List[str] = field(default_factory=lambda: list(INSTANCES))
    repetitions: int = 10
    seed: int = 1
    time_limit: float = 600.0                    # s per run
    params: Dict = field(default_factory=dict)   # localization parameters over the paper's
                                                 # (with the heading range of `heading`)
    heading: str = "narrow"                      # global start's heading range (parameters.HEADINGS)
    vehicle: str = "omni"                        # how the robot drives (experiments.vehicles.VEHICLES)
    camera: str = DEFAULT_CAMERA                    # the low-altitude stream: orthophoto crops or a flying camera
    flight: Optional[Dict] = None                # camera perspective: the flight profile's fields (all of them)
    canopy_height: Optional[float] = None        # camera perspective: the front end's planes (None: its defaults)
    canopy_relief: Optional[float] = None
    base_dir: str = "."                          # relative image paths are from the config's folder


TOP_KEYS = {"name", "orchards", "pairs", "trajectories", "noise", "instances", "repetitions", "seed",
            "time_limit", "params", "heading", "vehicle", "camera", "flight", "canopy_height", "canopy_relief"}
ORCHARD_KEYS = {"name", "seed", "snapshots", "spec"}
PAIR_KEYS = {"name", "orchard", "map", "tracking", "map_image", "tracking_image", "resolution", "registration",
             "tracking_light"}
REGISTRATIONS = ("auto", "none")
LIGHTS = ("same", "other")   # other: perception.evaluation.other_light, a later flight's light
NOISE_KEYS = {"name"} | {f.name for f in dataclasses.fields(NoiseModel)}
SPEC_KEYS = {f.name for f in dataclasses.fields(OrchardSpec)}


def _mapping(value, where):
    if not isinstance(value, dict):
        raise CampaignError(f"{where}: expected a mapping, got {type(value).__name__}")
    return value


def _list(value, where, nonempty=True):
    if not isinstance(value, list) or (nonempty and not value):
        raise CampaignError(f"{where}: expected a non-empty list")
    return value


def _text(value, where):
    """A name or path given as text (numbers are taken as text); a list or mapping is refused
    before it is turned into text, since YAML aliases can nest one into gigabytes."""
    if isinstance(value, (dict, list)) or value is None:
        raise CampaignError(f"{where}: expected a name, got {'nothing' if value is None else 'a ' + type(value).__name__}")
    return str(value)


def _names(value, where):
    """A non-empty list of plain names, each once (a list or mapping in it is refused before it is
    turned into text: YAML aliases can nest one into gigabytes)."""
    names = _list(value, where)
    for i, n in enumerate(names):
        if not isinstance(n, str):
            raise CampaignError(f"{where}[{i}]: expected a name, got a {type(n).__name__}")
        if n in names[:i]:
            raise CampaignError(f"{where}: '{n}' is given twice")
    return names


def _keys(d, allowed, where, required=()):
    unknown = sorted(set(d) - allowed)
    if unknown:
        raise CampaignError(f"{where}: unknown key{'s' if len(unknown) > 1 else ''} {', '.join(unknown)} "
                            f"(known: {', '.join(sorted(allowed))})")
    for key in required:
        if key not in d:
            raise CampaignError(f"{where}: '{key}' is required")


def _shown(value):
    """A value for a message: a list or mapping by its kind only (YAML aliases can nest one into
    gigabytes of text), anything else cut to a line."""
    if isinstance(value, (dict, list)):
        return f"a {type(value).__name__}"
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _number(d, key, where, kind=float, minimum=None, default=None):
    value = d.get(key, default)
    raw = value
    try:
        if isinstance(value, (bool, dict, list)):
            raise TypeError
        value = float(value)
    except (TypeError, ValueError):
        raise CampaignError(f"{where}.{key}: expected a number, got {_shown(raw)}") from None
    if not math.isfinite(value):
        raise CampaignError(f"{where}.{key}: must be finite, got {_shown(raw)}")
    if kind is int:
        if value != round(value):
            raise CampaignError(f"{where}.{key}: expected a whole number, got {_shown(raw)}")
        value = int(round(value))
    if minimum is not None and value < minimum:
        raise CampaignError(f"{where}.{key}: must be >= {minimum}, got {value}")
    return value


MAX_RUNS = 1_000_000        # a campaign's runs: each is a file pair under --out
MAX_SEED = 2**32 - 1        # the seeds numpy's and the filter's generators both take

# Orchard and pair names become folder names under --out: one plain path component.
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")


def _unique(names, where):
    seen = set()
    for i, n in enumerate(names):
        if not _NAME.fullmatch(n):
            raise CampaignError(f"{where}[{i}].name: '{n}' is not a plain name (letters, digits, '_', '-' "
                                "and '.', not starting with '.' or '-'): it names a folder under --out")
        if n in seen:
            raise CampaignError(f"{where}[{i}].name: '{n}' is used twice")
        seen.add(n)


def parse(data, base_dir=".") -> Campaign:
    d = _mapping(data, "config")
    _keys(d, TOP_KEYS, "config", required=("pairs", "trajectories"))
    orchards = _orchards(d)
    pairs = _pairs(d, {o.name: o for o in orchards}, base_dir)
    trajectories = _choices(d["trajectories"], "trajectories", TRAJECTORIES, "trajectory")
    noise = _noise(d)
    instances = _choices(d.get("instances", list(INSTANCES)), "instances", INSTANCES, "instance")
    params, heading, vehicle = _filter(d)
    camera, flight, planes = _camera(d, instances, base_dir)
    repetitions = _number(d, "repetitions", "config", int, 1, 10)
    total = len(pairs) * len(trajectories) * len(noise) * len(instances) * repetitions
    if total > MAX_RUNS:   # checked before the list of runs is made
        raise CampaignError(f"{total} runs ({len(pairs)} pairs x {len(trajectories)} trajectories x {len(noise)} "
                            f"noise x {len(instances)} instances x {repetitions} repetitions): over the limit of "
                            f"{MAX_RUNS}; split it into campaigns")
    seed = _number(d, "seed", "config", int, 0, 1)
    if seed > MAX_SEED - repetitions:
        raise CampaignError(f"config.seed: must be <= {MAX_SEED - repetitions} (each repetition adds one), got {seed}")
    return Campaign(name=_text(d.get("name", "campaign"), "config.name"), orchards=orchards, pairs=pairs,
                    trajectories=trajectories, noise=noise, instances=instances,
                    repetitions=repetitions, seed=seed,
                    time_limit=_number(d, "time_limit", "config", float, 1.0, 600.0),
                    params=dict(params), heading=str(heading), vehicle=str(vehicle),
                    camera=camera, flight=flight, canopy_height=planes[0], canopy_relief=planes[1],
                    base_dir=os.path.abspath(base_dir))


def _orchards(d):
    orchards = []
    for i, o in enumerate(_list(d.get("orchards", []), "orchards", nonempty=False)):
        where = f"orchards[{i}]"
        _keys(_mapping(o, where), ORCHARD_KEYS, where, required=("name",))
        spec = _mapping(o.get("spec", {}), f"{where}.spec")
        _keys(spec, SPEC_KEYS, f"{where}.spec")
        for key, value in spec.items():
            if isinstance(value, (dict, list)):
                raise CampaignError(f"{where}.spec.{key}: expected a number or a name, got {_shown(value)}")
        try:
            OrchardSpec(**spec).validate()
        except (TypeError, ValueError) as e:
            raise CampaignError(f"{where}.spec: {e}") from None
        orchards.append(Orchard(_text(o["name"], f"{where}.name"), _number(o, "seed", where, int, default=1),
                                _number(o, "snapshots", where, int, 2, default=4), dict(spec)))
    _unique([o.name for o in orchards], "orchards")
    return orchards


def _pairs(d, by_name, base_dir):
    pairs = []
    for i, p in enumerate(_list(d["pairs"], "pairs")):
        where = f"pairs[{i}]"
        _keys(_mapping(p, where), PAIR_KEYS, where)
        pair = _synthetic_pair(p, where, by_name) if "orchard" in p else _image_pair(p, where, base_dir)
        pair.registration = _choice(p, "registration", where, REGISTRATIONS, "auto")
        pair.tracking_light = _choice(p, "tracking_light", where, LIGHTS, "same")
        pairs.append(pair)
    _unique([p.name for p in pairs], "pairs")
    return pairs


def _synthetic_pair(p, where, by_name):
    if "map_image" in p or "tracking_image" in p:
        raise CampaignError(f"{where}: give either 'orchard' (synthetic) or 'map_image' + "
                            "'tracking_image', not both")
    o = by_name.get(p["orchard"])
    if o is None:
        raise CampaignError(f"{where}.orchard: no orchard named '{p['orchard']}' "
                            f"(orchards: {', '.join(by_name) or 'none'})")
    m, t = _number(p, "map", where, int, 0, 0), _number(p, "tracking", where, int, 0, 1)
    for key, k in (("map", m), ("tracking", t)):
        if k >= o.snapshots:
            raise CampaignError(f"{where}.{key}: snapshot {k}, but orchard '{o.name}' has "
                                f"{o.snapshots} (0-{o.snapshots - 1})")
    return Pair(_text(p.get("name", f"{o.name}_{m}-{t}"), f"{where}.name"), orchard=o.name, map=m, tracking=t)


def _image_pair(p, where, base_dir):
    _keys(p, PAIR_KEYS, where, required=("map_image", "tracking_image"))
    images = {}
    for key in ("map_image", "tracking_image"):
        path = os.path.join(base_dir, os.path.expanduser(_text(p[key], f"{where}.{key}")))
        if not os.path.isfile(path):
            raise CampaignError(f"{where}.{key}: {path}: no such file")
        images[key] = os.path.abspath(path)
    if "resolution" in p:
        res = _number(p, "resolution", where)
        if not res > 0:
            raise CampaignError(f"{where}.resolution: must be > 0 m/px, got {res}")
    else:   # as run_experiment: a GeoTIFF's own scale
        try:
            res = file_resolution(images["map_image"])[0]
        except ImageError as e:
            raise CampaignError(f"{where}.resolution: not given, and the map image gives none: {e}") from None
    name = p.get("name", os.path.splitext(os.path.basename(images["tracking_image"]))[0])
    return Pair(_text(name, f"{where}.name"), resolution=res, **images)


def _choice(d, key, where, known, default):
    value = _text(d.get(key, default), f"{where}.{key}")
    if value not in known:
        raise CampaignError(f"{where}.{key}: must be one of {', '.join(known)}, got '{value}'")
    return value


def _choices(value, where, known, what):
    """A list of names, each once and each one of `known`."""
    names = _names(value, where)
    for i, n in enumerate(names):
        if n not in known:
            raise CampaignError(f"{where}[{i}]: unknown {what} '{n}' (known: {', '.join(known)})")
    return names


def _noise(d):
    noise = []
    for i, n in enumerate(_list(d.get("noise", [{"name": "none"}]), "noise")):
        where = f"noise[{i}]"
        _keys(_mapping(n, where), NOISE_KEYS, where, required=("name",))
        values = {k: _number(n, k, where) for k in n if k != "name"}
        try:
            noise.append(Noise(_text(n["name"], f"{where}.name"), NoiseModel(**values)))
        except ValueError as e:
            raise CampaignError(f"{where}: {e}") from None
    _unique([n.name for n in noise], "noise")
    return noise


def _filter(d):
    """The filter's parameters with the heading range and the vehicle's motion model applied."""
    from canopy_mcl.localization import parameters
    params = _mapping(d.get("params", {}), "params")
    if params:
        _check_params(params)
    heading = _text(d.get("heading", "narrow"), "heading")
    if heading not in parameters.HEADINGS:
        raise CampaignError(f"heading: unknown heading range '{heading}' (known: {', '.join(parameters.HEADINGS)})")
    try:
        params = parameters.with_heading(params, heading) if "heading" in d else params
    except ValueError as e:
        raise CampaignError(f"heading: {e}") from None
    vehicle = _text(d.get("vehicle", "omni"), "vehicle")
    if vehicle not in parameters.VEHICLE_MODELS:
        raise CampaignError(f"vehicle: unknown vehicle '{vehicle}' (known: {', '.join(parameters.VEHICLE_MODELS)})")
    params = parameters.with_vehicle(params, vehicle) if "vehicle" in d else params
    return params, heading, vehicle


def _camera(d, instances, base_dir):
    """camera, the flight profile's fields (None for ortho) and the front end's planes, as
    run_experiment's --camera, --flight, --canopy-height and --canopy-relief take them."""
    from canopy_mcl.experiments.camera_flight import FlightProfile, relief_planes
    camera = _text(d.get("camera", DEFAULT_CAMERA), "camera")
    if camera not in CAMERAS:
        raise CampaignError(f"camera: unknown camera '{camera}' (known: {', '.join(CAMERAS)})")
    given = [k for k in ("flight", "canopy_height", "canopy_relief") if k in d]
    if camera == "ortho":
        if given:
            raise CampaignError(f"{given[0]}: applies to camera: perspective")
        return camera, None, (None, None)
    if "trunks" in instances:
        raise CampaignError("instances: camera: perspective scans the canopies a camera sees; the trunk "
                            "reference has no camera (instances: [canopies])")
    flight = d.get("flight", {})
    try:
        if isinstance(flight, str):   # a profile file, relative to the config's folder
            path = os.path.join(base_dir, os.path.expanduser(flight))
            if not os.path.isfile(path):
                raise CampaignError(f"flight: {path}: no such flight profile")
            profile = FlightProfile.load(path)
        else:
            profile = FlightProfile.from_dict(_mapping(flight, "flight"))
        profile.check()
    except CampaignError:
        raise
    except ValueError as e:
        raise CampaignError(f"flight: {e}") from None
    height, relief = (_number(d, key, "config", minimum=0.0) if key in d else None
                      for key in ("canopy_height", "canopy_relief"))
    try:
        relief_planes(height, relief)
    except ValueError as e:
        raise CampaignError(str(e)) from None
    return camera, dataclasses.asdict(profile), (height, relief)


def _check_params(params):
    """Localization parameter names and values, by the core's parameter table (its messages
    name the parameter)."""
    from canopy_mcl.localization import parameters
    for key, value in params.items():   # alone first, so that the message names the key path
        try:
            parameters.check({key: value})
        except ValueError as e:
            why = str(e).removeprefix(f"{key}: ")
            raise CampaignError(f"params.{key}: {why}") from None
    try:
        parameters.check(params)
    except ValueError as e:    # values that only clash together (min above max)
        raise CampaignError(f"params: {e}") from None
    if params.get("threads", 1) != 1:   # each worker runs one filter at a time, on one core
        raise CampaignError(f"params.threads: a campaign runs one filter thread per Dask worker, got "
                            f"{params['threads']}; use --workers for more cores")


MAX_CONFIG_VALUES = 100_000   # a config's values with its YAML aliases expanded


def _check_size(data):
    """Refuses a config whose aliases expand to more than MAX_CONFIG_VALUES values (a "billion
    laughs" nest), counting each alias as often as it is used and stopping at the limit."""
    count, stack = 0, [data]
    while stack:
        value = stack.pop()
        count += 1
        if count > MAX_CONFIG_VALUES:
            raise CampaignError(f"more than {MAX_CONFIG_VALUES} values once its YAML aliases are expanded: "
                                "not a campaign config")
        if isinstance(value, dict):
            stack.extend(value.values())
        elif isinstance(value, list):
            stack.extend(value)


def load(path, base_dir=None) -> Campaign:
    """The campaign of the YAML at `path`; relative image paths are from base_dir (default:
    the YAML's folder)."""
    if not os.path.isfile(path):
        raise CampaignError(f"{path}: no such campaign config")
    with open(path) as f:
        try:
            data = yaml.safe_load(f)
        except yaml.YAMLError as e:
            raise CampaignError(f"{path}: not valid YAML ({e})") from None
    try:
        _check_size(data)
        return parse(data, base_dir or os.path.dirname(os.path.abspath(path)))
    except CampaignError as e:
        raise CampaignError(f"{path}: {e}") from None


@dataclass(frozen=True)
class Run:
    """One repetition of one experiment: the unit a campaign runs, records and resumes."""
    pair: str
    trajectory: str
    noise: str
    instance: str
    repetition: int
    seed: int

    @property
    def id(self):
        return f"{self.pair}/{self.trajectory}/{self.noise}/{self.instance}/{self.repetition:02d}"


def runs(c: Campaign) -> List[Run]:
    """Every run, pair by pair (runs of a pair share its scene), repetition k with seed + k."""
    return [Run(p.name, t, n.name, s, k, c.seed + k)
            for p in c.pairs for t in c.trajectories for n in c.noise for s in c.instances
            for k in range(c.repetitions)]
