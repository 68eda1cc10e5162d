"""Grasp objects: the experiments of thesis chapters 2 and 3, and random novel objects.

Each object carries the physical parameters of the plant of (3.4), (3.5), (3.7). The
thesis publishes, per experiment, the object mass (figure captions and table headings),
the initial grasp force (figure captions) and the ground-truth minimal force F_gt
(tables 2.5, 3.1-3.3). It does not publish friction, COM offset or inertia, so they are
derived so that the object's true minimal force equals the published F_gt:

* translational experiments (table 3.1, 3.3 cylinder, table 2.5 bottles): the demand is
  carried by linear friction, F_gt = m g cos(phi) / mu, so ``mu = m g cos(phi) / F_gt``;
  the COM sits close to the contact (r = 2 mm) so rotation needs much less force.
* rotational experiments (table 3.2, 3.3 rolled box): the demand is the gravity torque,
  F_gt = m g r cos(phi) / beta, with the rotational friction coefficient of the round
  anti-slip pad (beta = 2/3 mu rho for a disc of radius rho = 10 mm under uniform
  pressure, mu = 0.65), so ``r = F_gt beta / (m g cos(phi))``.

The chapter-2 bottle masses are not published; with mu = 1.5 (table 2.1) the masses
follow from F_gt: ``m = F_gt mu / g``.

Static and kinetic friction. ``mu`` and ``beta_m`` are the kinetic coefficients: a slipping
object is braked by ``mu F`` (3.4) and ``beta F`` (3.5). An object at rest between the
pads stays stuck until its load exceeds the static friction ``static_ratio`` times that
(``mu_s = static_ratio mu``, ``beta_s = static_ratio beta``). ``f_gt_n`` is the force that
immobilises the object whatever it does, the kinetic one (``m g cos(phi) / mu``): it stops
a slip and holds; below it and above ``f_static_n`` an object at rest stays held until
something (a slip, a jerk of the arm) sets it sliding, and then it does not stop. Novel
objects draw ``static_ratio`` uniformly in :data:`STATIC_RATIO_RANGE` from a stream of their
own (seed and index), so the other draws are unchanged. The catalog objects take
:data:`CATALOG_STATIC_RATIO`: the thesis publishes one F_gt per object and no static
coefficient, so the catalog keeps it and the published F_gt as the kinetic minimum.

The base. A novel object rests on a base centred under its COM, the base's edge on the
COM side ``base_edge_m = com_offset_m + base_half_length_m`` from the contact; when the
arm lifts an object whose weight the pads carry but not its gravity torque, it tips about
that edge (the plant's lift). The novel objects draw the half-length uniformly in
:data:`BASE_HALF_LENGTH_RANGE` from a stream of their own. The catalog objects reproduce
the thesis' experiments, where a stand under the object was removed once the initial grasp
was made (section 3.4) and no tipping was seen or published: their ``base_half_length_m``
is None, a stand that holds the object level until the pads carry its weight, after which
(3.4), (3.5) govern it, as with the stand taken away.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

import numpy as np

from grasp_common.constants import G

PAD_RADIUS_M = 0.010
PAD_MU = 0.65
PAD_BETA_M = 2.0 / 3.0 * PAD_MU * PAD_RADIUS_M  # rotational friction of a disc pad, m


@dataclass(frozen=True)
class GraspObject:
    """Physical parameters of one object held between the fingers.

    Attributes
    ----------
    mass_kg : object mass m.
    mu : kinetic linear friction coefficient of (3.4).
    beta_m : kinetic rotational friction coefficient of (3.5): friction torque per
        newton, m.
    com_offset_m : r, distance of the COM from the rotation axis at the contact (3.3).
    inertia_kgm2 : I about the rotation axis through the contact (3.5).
    stiffness_n_per_m : object stiffness; deformation = F_a / stiffness.
    crush_force_n : force above which the object is damaged.
    width_m : object width between the pads.
    roll_rad : gripper roll phi; gravity in the finger plane is g cos(phi).
    pivot_offset_m : offset of the rotation axis from the midpoint of the two mice along
        their baseline, towards mouse 1; a rotation then also shows as common-mode slip
        (3.28) of ``pivot_offset_m * w``.
    initial_force_n : initial grasp force of the experiment (figure captions), N.
    published_f_gt_n : F_gt published by the thesis, N (None for generated objects).
    static_ratio : mu_s / mu (= beta_s / beta): static friction over kinetic, >= 1.
    base_half_length_m : half the length of the object's base along the line from the
        contact to the COM, the base centred under the COM; the object tips about the base
        edge on the COM side, :attr:`base_edge_m` from the contact. None: a stand that
        holds the object level until the pads carry its weight (the thesis' experiments,
        module docstring).
    """

    name: str
    mass_kg: float
    mu: float
    beta_m: float
    com_offset_m: float
    inertia_kgm2: float
    stiffness_n_per_m: float
    crush_force_n: float
    width_m: float = 0.06
    roll_rad: float = 0.0
    pivot_offset_m: float = 0.0
    initial_force_n: float = 1.7
    published_f_gt_n: float | None = None
    motion: str = "translational"
    source: str = ""
    static_ratio: float = 1.0
    base_half_length_m: float | None = None

    def __post_init__(self) -> None:
        for field in (
            "mass_kg",
            "mu",
            "beta_m",
            "inertia_kgm2",
            "stiffness_n_per_m",
            "crush_force_n",
            "width_m",
        ):
            value = getattr(self, field)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"object '{self.name}': {field} must be > 0, got {value!r}")
        half = self.base_half_length_m
        if half is not None and not (math.isfinite(half) and 0.0 < half < 1.0):
            raise ValueError(
                f"object '{self.name}': base_half_length_m must be in (0, 1) m or None, "
                f"got {half!r}"
            )
        if not 0.0 <= self.com_offset_m < 1.0:
            raise ValueError(f"object '{self.name}': com_offset_m must be in [0, 1) m")
        if not abs(self.roll_rad) < math.pi / 2:
            raise ValueError(f"object '{self.name}': |roll_rad| must be < pi/2")
        if not (math.isfinite(self.static_ratio) and 1.0 <= self.static_ratio <= 3.0):
            raise ValueError(
                f"object '{self.name}': static_ratio must be in [1, 3], got {self.static_ratio!r}"
            )

    @property
    def mu_s(self) -> float:
        """Static linear friction coefficient, ``static_ratio * mu``."""
        return self.static_ratio * self.mu

    @property
    def beta_s_m(self) -> float:
        """Static rotational friction coefficient, ``static_ratio * beta_m``, m."""
        return self.static_ratio * self.beta_m

    @property
    def base_edge_m(self) -> float | None:
        """Horizontal distance from the contact to the base edge it tips on, m (None: a stand)."""
        half = self.base_half_length_m
        return None if half is None else self.com_offset_m + half

    @property
    def f_translational_n(self) -> float:
        """Minimal force against translational slip, m g cos(phi) / mu, from (3.4)."""
        return self.mass_kg * G * math.cos(self.roll_rad) / self.mu

    @property
    def f_rotational_n(self) -> float:
        """Minimal force against rotational slip at theta = 0, m g r cos(phi) / beta (3.5)."""
        return self.mass_kg * G * self.com_offset_m * math.cos(self.roll_rad) / self.beta_m

    @property
    def f_gt_n(self) -> float:
        """True minimal grasp force: the larger of the two demands."""
        return max(self.f_translational_n, self.f_rotational_n)

    @property
    def f_static_n(self) -> float:
        """Force below which the object at rest starts to slip: ``f_gt_n / static_ratio``.

        Both demands scale with the static ratio.
        """
        return self.f_gt_n / self.static_ratio

    def to_dict(self) -> dict:
        """Return the fields as a dict, with the derived ``f_gt_n`` and ``f_static_n``."""
        d = asdict(self)
        d["f_gt_n"] = self.f_gt_n
        d["f_static_n"] = self.f_static_n
        return d


CATALOG_STATIC_RATIO = 1.0
"""mu_s / mu_k of the catalog objects (module docstring)."""
STATIC_RATIO_RANGE = (1.0, 1.4)
"""mu_s / mu_k of the novel objects: uniform in this range, per object."""
_STATIC_STREAM = 0x5717C  # tags the per-object stream of the static ratio


def static_ratio_of(seed: int | None, index: int) -> float:
    """Draw the static ratio of novel object ``index`` of seed ``seed`` from its own stream."""
    rng = np.random.default_rng(None if seed is None else [_STATIC_STREAM, seed, index])
    return float(rng.uniform(*STATIC_RATIO_RANGE))


BASE_HALF_LENGTH_RANGE = (0.02, 0.06)
"""Half the base length of the novel objects, m: uniform in this range, per object."""
_BASE_STREAM = 0xBA5E  # tags the per-object stream of the base length


def base_half_length_of(seed: int | None, index: int) -> float:
    """Draw the base half-length of novel object ``index`` of seed ``seed`` from its own stream."""
    rng = np.random.default_rng(None if seed is None else [_BASE_STREAM, seed, index])
    return float(rng.uniform(*BASE_HALF_LENGTH_RANGE))


def _box_inertia(mass: float, height: float, depth: float, r: float) -> float:
    """I about the contact axis: a box's central inertia plus m r^2 (parallel axes)."""
    return mass * (height**2 + depth**2) / 12.0 + mass * r**2


def translational(
    name: str,
    mass_kg: float,
    f_gt: float,
    initial: float,
    *,
    size=(0.20, 0.06),
    stiffness=4000.0,
    crush=40.0,
    roll=0.0,
    source: str = "",
) -> GraspObject:
    """Build an object whose F_gt is set by linear friction: mu = m g cos(phi) / F_gt."""
    mu = mass_kg * G * math.cos(roll) / f_gt
    r = 0.002
    return GraspObject(
        name=name,
        mass_kg=mass_kg,
        mu=mu,
        beta_m=PAD_BETA_M,
        com_offset_m=r,
        inertia_kgm2=_box_inertia(mass_kg, *size, r),
        stiffness_n_per_m=stiffness,
        crush_force_n=crush,
        width_m=size[1],
        roll_rad=roll,
        initial_force_n=initial,
        published_f_gt_n=f_gt,
        motion="translational",
        source=source,
        static_ratio=CATALOG_STATIC_RATIO,
    )


def rotational(
    name: str,
    mass_kg: float,
    f_gt: float,
    initial: float,
    *,
    size=(0.20, 0.06),
    stiffness=3000.0,
    crush=30.0,
    roll=0.0,
    pivot_offset=0.002,
    source: str = "",
) -> GraspObject:
    """Build an object whose F_gt is set by the gravity torque: r = F_gt beta / (m g cos(phi))."""
    r = f_gt * PAD_BETA_M / (mass_kg * G * math.cos(roll))
    obj = GraspObject(
        name=name,
        mass_kg=mass_kg,
        mu=PAD_MU,
        beta_m=PAD_BETA_M,
        com_offset_m=r,
        inertia_kgm2=_box_inertia(mass_kg, *size, r),
        stiffness_n_per_m=stiffness,
        crush_force_n=crush,
        width_m=size[1],
        roll_rad=roll,
        pivot_offset_m=pivot_offset,
        initial_force_n=initial,
        published_f_gt_n=f_gt,
        motion="rotational",
        source=source,
        static_ratio=CATALOG_STATIC_RATIO,
    )
    if obj.f_translational_n >= f_gt:
        raise ValueError(f"object '{name}': translation would need more than F_gt")
    return obj


def _catalog() -> dict[str, GraspObject]:
    objs = [
        # Table 3.1 (translational), initial forces from figures 3.6 and 3.7.
        translational(
            "box1",
            0.340,
            5.10,
            1.70,
            size=(0.19, 0.05),
            stiffness=8000.0,
            source="table 3.1, figure 3.6: 340 g box of sand",
        ),
        translational(
            "sand_bottle_284",
            0.284,
            4.20,
            1.70,
            size=(0.18, 0.065),
            stiffness=8000.0,
            source="table 3.1, figure 3.7: 284 g sand bottle",
        ),
        # Table 3.2 (rotational), initial forces from figures 3.9-3.12.
        rotational(
            "box2",
            0.068,
            3.30,
            1.85,
            size=(0.16, 0.04),
            stiffness=5000.0,
            source="table 3.2, figure 3.9: 68 g box",
        ),
        rotational(
            "box3",
            0.113,
            5.40,
            2.00,
            size=(0.19, 0.05),
            stiffness=1500.0,
            source="table 3.2, figure 3.10: 113 g box (low deformation)",
        ),
        rotational(
            "sand_bottle_113",
            0.113,
            6.80,
            1.80,
            size=(0.15, 0.05),
            stiffness=9000.0,
            source="table 3.2, figure 3.11: 113 g sand bottle",
        ),
        rotational(
            "water_bottle_113",
            0.113,
            8.00,
            1.84,
            size=(0.15, 0.05),
            stiffness=2000.0,
            source="table 3.2, figure 3.12: 113 g water bottle (low deformation)",
        ),
        # Table 3.3: cylindrical bottle (translational) and box 3 with a 30 degree roll.
        translational(
            "water_bottle_cyl",
            0.275,
            4.10,
            2.17,
            size=(0.20, 0.065),
            stiffness=6000.0,
            source="table 3.3, figure 3.14: 275 g cylindrical bottle",
        ),
        rotational(
            "box3_rolled30",
            0.113,
            4.00,
            1.60,
            size=(0.19, 0.05),
            stiffness=6000.0,
            roll=math.radians(30.0),
            source="table 3.3, figure 3.15: 113 g box, gripper rolled 30 degrees",
        ),
        # Table 2.5 (chapter 2), initial forces from figures 2.8 and 2.9; mu = 1.5.
        translational(
            "half_bottle",
            1.80 * 1.5 / G,
            1.80,
            1.41,
            size=(0.20, 0.065),
            stiffness=1500.0,
            source="table 2.5, figure 2.8: half-filled bottle",
        ),
        translational(
            "full_bottle",
            3.10 * 1.5 / G,
            3.10,
            1.43,
            size=(0.20, 0.065),
            stiffness=3000.0,
            source="table 2.5, figure 2.9: fully-filled bottle",
        ),
    ]
    return {o.name: o for o in objs}


CATALOG: dict[str, GraspObject] = _catalog()
CHAPTER3 = (
    "box1",
    "sand_bottle_284",
    "box2",
    "box3",
    "sand_bottle_113",
    "water_bottle_113",
    "water_bottle_cyl",
    "box3_rolled30",
)
CHAPTER2 = ("half_bottle", "full_bottle")

# Chapter-2 simulation object (table 2.1): m = 0.5 kg, mu = 1.5, W/mu = 3.27 N.
CH2_SIM = GraspObject(
    name="ch2_sim",
    mass_kg=0.5,
    mu=1.5,
    beta_m=PAD_BETA_M,
    com_offset_m=0.0,
    inertia_kgm2=1e-3,
    stiffness_n_per_m=1e9,
    crush_force_n=1e3,
    initial_force_n=2.0,
    published_f_gt_n=3.26,
    source="table 2.1",
)


def get_object(name: str) -> GraspObject:
    """Return a catalog object by name, with a clear error listing the names."""
    try:
        return CATALOG[name]
    except KeyError:
        raise KeyError(f"unknown object '{name}'; known: {', '.join(CATALOG)}") from None


# Ranges of the random novel-object generator (uniform unless noted).
NOVEL_RANGES = {
    "mass_kg": (0.05, 0.50),
    "mu": (0.4, 1.2),
    "pad_radius_m": (0.006, 0.012),
    "com_offset_m": (0.0, 0.035),
    "height_m": (0.08, 0.22),
    "depth_m": (0.03, 0.08),
    "stiffness_n_per_m": (1500.0, 8000.0),  # log-uniform
    "roll_rad": (0.0, math.radians(40.0)),
    "pivot_offset_m": (-0.004, 0.004),
    "initial_force_n": (1.5, 2.5),
    "crush_margin": (4.0, 8.0),  # crush force = margin x F_gt (at least 15 N)
}


def random_objects(n: int, seed: int | None = None) -> list[GraspObject]:
    """Draw ``n`` random novel objects from :data:`NOVEL_RANGES` (reproducible by seed).

    Each has a static ratio from :func:`static_ratio_of` and a base from
    :func:`base_half_length_of`.
    """
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        u = {k: rng.uniform(*v) for k, v in NOVEL_RANGES.items() if k != "stiffness_n_per_m"}
        lo, hi = NOVEL_RANGES["stiffness_n_per_m"]
        stiffness = float(np.exp(rng.uniform(math.log(lo), math.log(hi))))
        beta = 2.0 / 3.0 * u["mu"] * u["pad_radius_m"]
        m, r = u["mass_kg"], u["com_offset_m"]
        obj = GraspObject(
            name=f"novel_{len(out):04d}",
            mass_kg=m,
            mu=u["mu"],
            beta_m=beta,
            com_offset_m=r,
            inertia_kgm2=_box_inertia(m, u["height_m"], u["depth_m"], r),
            stiffness_n_per_m=stiffness,
            crush_force_n=1.0,
            width_m=u["depth_m"],
            roll_rad=u["roll_rad"],
            pivot_offset_m=u["pivot_offset_m"],
            initial_force_n=u["initial_force_n"],
            motion="novel",
            source=f"random seed {seed}",
        )
        if obj.f_gt_n > 25.0:  # beyond what the gripper may squeeze: redraw
            continue
        crush = max(15.0, u["crush_margin"] * obj.f_gt_n)
        motion = "rotational" if obj.f_rotational_n > obj.f_translational_n else "translational"
        out.append(
            replace(
                obj,
                crush_force_n=crush,
                motion=motion,
                static_ratio=static_ratio_of(seed, len(out)),
                base_half_length_m=base_half_length_of(seed, len(out)),
            )
        )
    return out
