"""The road under each wheel: a friction map and an ISO 8608 road profile, packed for the kernels.

Two parameter objects (frozen, validated; a ConfigError names the bad field) and one packed
array:

* :class:`FrictionMap`: the peak friction coefficient mu at a point (X, Y) of the road plane
  (global frame of :mod:`abs_gym.physics.body`: X forward at t = 0, Y to the right, metres;
  the car starts with its reference point O at X = Y = 0 heading along +X). Kinds:

  - ``"uniform"``: ``mu_a`` everywhere;
  - ``"split"``: ``mu_a`` left of the line Y = ``y0`` (Y < y0), ``mu_b`` right of it;
  - ``"jump"``: ``mu_a`` before the line X = ``x0`` (X < x0), ``mu_b`` from it on
    (high -> low: ``mu_a > mu_b``; low -> high: ``mu_a < mu_b``);
  - ``"checkerboard"``: squares of ``cell_x`` x ``cell_y`` metres, ``mu_a`` on the square
    whose corner is (``x0``, ``y0``), alternating with ``mu_b``;
  - ``"patches"``: ``mu_a`` everywhere except on up to :data:`MAX_PATCHES` rectangles
    ``(x_lo, x_hi, y_lo, y_hi, mu)`` (the first rectangle containing the point wins;
    +-inf allowed for half-planes and strips).

  Each wheel's tyre sees the mu under its own contact point each step (the kernel computes the
  contact point's global position from the body position, yaw angle and the corner offsets).
  mu acts through the per-wheel LMUX/LMUY multipliers of the friction scaling
  (:mod:`abs_gym.params.surface`): the map's distinct mu values become per-wheel multiplier
  pairs at the static wheel loads, computed once in Python.

* :class:`RoadProfile`: an ISO 8608 (2016) road of class A-H: displacement PSD
  ``Gd(n) = Gd(n0) (n/n0)^-w`` with ``n0 = 0.1`` cycles/m, waviness ``w = 2`` and
  ``Gd(n0) = 16e-6 * 4^k`` m^3 for class index k (A = 0: 16e-6, B: 64e-6, C: 256e-6,
  D: 1024e-6, the geometric means of the class bands). Synthesised in Python from ``seed`` as a
  sum of cosines with random phases on the frequencies ``k / length`` in [n_min, n_max]
  (amplitudes ``sqrt(2 Gd(n_k) dn)``, the random-phase method; inverse FFT on a periodic grid
  of ``dx``), one profile per track: the left wheels ride the left track, the right wheels the
  right track, both functions of X, so the rear wheels see the front wheels' road one
  wheelbase later (delay = wheelbase / speed when driving straight). ``track_correlation`` c
  mixes the tracks: right = c left + sqrt(1 - c^2) independent (same PSD, correlation c).
  The road height h(X) (up positive) raises the ground under the tyre spring: tyre deflection
  = static deflection + z_unsprung + h, deflection rate + dh/dX * dX_contact/dt. Beyond the
  grid the profile repeats (it is periodic by construction, so without a step). It fades in
  linearly over ``fade_length`` metres from X = ``fade_start`` so that the car starts on level
  ground. Point contact (no tyre enveloping): the default ``n_max`` = 2.83 cycles/m, the upper
  end of ISO 8608's band (wavelength 0.35 m, about twice a car tyre's contact length), stands in
  for the contact patch's filtering of shorter waves.

* :func:`pack_road`: the one packed float64 array ``road`` the kernels read (layout
  :mod:`abs_gym.physics.road`): header, per-region per-wheel friction multipliers, the patch
  table and, when a profile is set, the two height tracks.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from abs_gym.errors import ConfigError
from abs_gym.physics import road as R

KINDS = ("uniform", "split", "jump", "checkerboard", "patches")
MAX_PATCHES = R.MAX_PATCHES
ISO_CLASSES = ("A", "B", "C", "D", "E", "F", "G", "H")
N0 = 0.1  # [cycles/m] reference spatial frequency of ISO 8608
WAVINESS = 2.0  # ISO 8608 waviness w of the classification
MU_MAX = 1.5


def iso8608_gd0(iso_class: str) -> float:
    """Gd(n0) [m^3] of an ISO 8608 class (geometric mean of the class band): 16e-6 * 4^k."""
    if not isinstance(iso_class, str) or iso_class.upper() not in ISO_CLASSES:
        raise ConfigError(
            f"unknown ISO 8608 road class {iso_class!r}; valid: {', '.join(ISO_CLASSES)}"
        )
    return 16.0e-6 * 4.0 ** ISO_CLASSES.index(iso_class.upper())


def _mu_ok(obj, name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{type(obj).__name__}.{name} must be a number, got {value!r}")
    v = float(value)
    if not (math.isfinite(v) and 0.0 < v <= MU_MAX):
        raise ConfigError(f"{type(obj).__name__}.{name} must be in (0, {MU_MAX}], got {value!r}")
    return v


def _num(obj, name: str, value, *, finite=True, positive=False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{type(obj).__name__}.{name} must be a number, got {value!r}")
    v = float(value)
    if finite and not math.isfinite(v):
        raise ConfigError(f"{type(obj).__name__}.{name} must be finite, got {value!r}")
    if positive and not v > 0.0:
        raise ConfigError(f"{type(obj).__name__}.{name} must be positive, got {value!r}")
    return v


@dataclasses.dataclass(frozen=True)
class FrictionMap:
    """Peak friction coefficient over the road plane (module docstring for the kinds).

    kind : one of :data:`KINDS`
    mu_a, mu_b : the two friction coefficients (meaning per kind; ``mu_b`` unused by
        ``"uniform"`` and ``"patches"``), each in (0, 1.5]
    x0 : [m] jump line X = x0 (``"jump"``), checkerboard origin X
    y0 : [m] split line Y = y0 (``"split"``, Y right positive), checkerboard origin Y
    cell_x, cell_y : [m] checkerboard square size
    patches : ``"patches"``: tuple of (x_lo, x_hi, y_lo, y_hi, mu) rectangles
    name : label (default derived from the kind and values)
    """

    kind: str = "uniform"
    mu_a: float = 0.85
    mu_b: float | None = None
    x0: float = 0.0
    y0: float = 0.0
    cell_x: float = 5.0
    cell_y: float = 5.0
    patches: tuple = ()
    name: str = ""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            from abs_gym.params.loading import closest

            guess = closest(str(self.kind), KINDS) if isinstance(self.kind, str) else None
            hint = f" (did you mean {guess!r}?)" if guess else ""
            raise ConfigError(
                f"FrictionMap.kind {self.kind!r} unknown{hint}; valid: {', '.join(KINDS)}"
            )
        set_ = object.__setattr__
        set_(self, "mu_a", _mu_ok(self, "mu_a", self.mu_a))
        needs_b = self.kind in ("split", "jump", "checkerboard")
        if needs_b:
            if self.mu_b is None:
                raise ConfigError(f"FrictionMap.mu_b is required for kind {self.kind!r}")
            set_(self, "mu_b", _mu_ok(self, "mu_b", self.mu_b))
        elif self.mu_b is not None:
            raise ConfigError(f"FrictionMap.mu_b is not used by kind {self.kind!r} (leave it None)")
        set_(self, "x0", _num(self, "x0", self.x0))
        set_(self, "y0", _num(self, "y0", self.y0))
        set_(self, "cell_x", _num(self, "cell_x", self.cell_x, positive=True))
        set_(self, "cell_y", _num(self, "cell_y", self.cell_y, positive=True))
        if self.kind == "patches":
            if isinstance(self.patches, (str, bytes)) or not isinstance(self.patches, Sequence):
                raise ConfigError("FrictionMap.patches must be a sequence of 5-tuples")
            if not 1 <= len(self.patches) <= MAX_PATCHES:
                raise ConfigError(
                    f"FrictionMap.patches must hold 1..{MAX_PATCHES} rectangles, "
                    f"got {len(self.patches)}"
                )
            out = []
            for j, pt in enumerate(self.patches):
                if isinstance(pt, (str, bytes)) or not isinstance(pt, Sequence) or len(pt) != 5:
                    raise ConfigError(
                        f"FrictionMap.patches[{j}] must be (x_lo, x_hi, y_lo, y_hi, mu), got {pt!r}"
                    )
                x_lo, x_hi, y_lo, y_hi = (
                    _num(self, f"patches[{j}][{k}]", pt[k], finite=False) for k in range(4)
                )
                if any(math.isnan(v) for v in (x_lo, x_hi, y_lo, y_hi)):
                    raise ConfigError(f"FrictionMap.patches[{j}] has a NaN bound")
                if not (x_lo < x_hi and y_lo < y_hi):
                    raise ConfigError(
                        f"FrictionMap.patches[{j}] must have x_lo < x_hi and y_lo < y_hi, got {pt!r}"
                    )
                out.append((x_lo, x_hi, y_lo, y_hi, _mu_ok(self, f"patches[{j}][4]", pt[4])))
            set_(self, "patches", tuple(out))
        elif self.patches:
            raise ConfigError(
                f"FrictionMap.patches is only used by kind 'patches', not {self.kind!r}"
            )
        if not isinstance(self.name, str):
            raise ConfigError(f"FrictionMap.name must be a string, got {self.name!r}")
        if not self.name:
            set_(self, "name", self._default_name())

    def _default_name(self) -> str:
        k = self.kind
        if k == "uniform":
            return f"mu={self.mu_a:g}"
        if k == "split":
            return f"split mu {self.mu_a:g}|{self.mu_b:g} (left|right)"
        if k == "jump":
            return f"mu jump {self.mu_a:g}->{self.mu_b:g} at X={self.x0:g} m"
        if k == "checkerboard":
            return (
                f"checkerboard mu {self.mu_a:g}/{self.mu_b:g} ({self.cell_x:g}x{self.cell_y:g} m)"
            )
        return f"mu {self.mu_a:g} with {len(self.patches)} patches"

    # ---- factories ---------------------------------------------------------------------------

    @classmethod
    def uniform(cls, mu: float, name: str = "") -> FrictionMap:
        return cls("uniform", mu, name=name)

    @classmethod
    def split(cls, mu_left: float, mu_right: float, y0: float = 0.0, name: str = "") -> FrictionMap:
        """``mu_left`` for Y < y0 (left, SAE Y right positive), ``mu_right`` for Y >= y0."""
        return cls("split", mu_left, mu_right, y0=y0, name=name)

    @classmethod
    def jump(cls, mu_before: float, mu_after: float, x0: float, name: str = "") -> FrictionMap:
        """``mu_before`` for X < x0, ``mu_after`` for X >= x0."""
        return cls("jump", mu_before, mu_after, x0=x0, name=name)

    @classmethod
    def checkerboard(
        cls, mu_a: float, mu_b: float, cell_x: float = 5.0, cell_y: float = 5.0,
        x0: float = 0.0, y0: float = 0.0, name: str = "",
    ) -> FrictionMap:  # fmt: skip
        return cls("checkerboard", mu_a, mu_b, x0=x0, y0=y0, cell_x=cell_x, cell_y=cell_y,
                   name=name)  # fmt: skip

    @classmethod
    def with_patches(cls, mu_base: float, patches, name: str = "") -> FrictionMap:
        return cls("patches", mu_base, patches=tuple(tuple(p) for p in patches), name=name)

    # ---- derived -----------------------------------------------------------------------------

    @property
    def regions(self) -> tuple[float, ...]:
        """mu of each region of the packed map: region 0 is the base (see :func:`pack_road`)."""
        k = self.kind
        if k == "uniform":
            return (self.mu_a,)
        if k == "split":
            return (self.mu_b, self.mu_a)  # base: right; patch Y < y0: left
        if k == "jump":
            return (self.mu_a, self.mu_b)  # base: before; patch X >= x0: after
        if k == "checkerboard":
            return (self.mu_a, self.mu_b)
        return (self.mu_a,) + tuple(p[4] for p in self.patches)

    @property
    def mu(self) -> float:
        """A reference mu (the env's ``mu`` / ideal distance, ``Result.surface.mu``): the
        uniform value; the mean of the two sides of a split or checkerboard; the mu at the start
        (X < x0) of a jump; the base mu of patches."""
        k = self.kind
        if k in ("split", "checkerboard"):
            return 0.5 * (self.mu_a + self.mu_b)
        return self.mu_a

    def mu_at(self, X, Y) -> np.ndarray:
        """mu at global points (X, Y) (NumPy; the same rule as the kernel)."""
        X = np.asarray(X, dtype=float)
        Y = np.asarray(Y, dtype=float)
        X, Y = np.broadcast_arrays(X, Y)
        k = self.kind
        if k == "uniform":
            return np.full(X.shape, self.mu_a)
        if k == "split":
            return np.where(Y < self.y0, self.mu_a, self.mu_b)
        if k == "jump":
            return np.where(X >= self.x0, self.mu_b, self.mu_a)
        if k == "checkerboard":
            par = (
                np.floor((X - self.x0) / self.cell_x) + np.floor((Y - self.y0) / self.cell_y)
            ) % 2
            return np.where(par == 0, self.mu_a, self.mu_b)
        out = np.full(X.shape, self.mu_a)
        done = np.zeros(X.shape, dtype=bool)
        for x_lo, x_hi, y_lo, y_hi, mu in self.patches:
            inside = (X >= x_lo) & (X < x_hi) & (Y >= y_lo) & (Y < y_hi) & ~done
            out[inside] = mu
            done |= inside
        return out


@dataclasses.dataclass(frozen=True)
class RoadProfile:
    """An ISO 8608 road profile (module docstring).

    iso_class : "A".."H" (A-D are the usual ones: smooth motorway to poor road)
    seed : int seed of the random phases (same seed -> the same road)
    length : [m] length of the periodic grid (the road repeats beyond it)
    dx : [m] grid spacing
    n_min, n_max : [cycles/m] band of the synthesis (ISO 8608: 0.011 .. 2.83)
    waviness : w of Gd(n) = Gd(n0) (n/n0)^-w (ISO classification: 2)
    gd0 : [m^3] Gd(n0); None = the class's geometric mean (:func:`iso8608_gd0`)
    track_correlation : correlation c in [0, 1] of the right track with the left
    fade_start, fade_length : [m] the profile rises linearly from 0 at X = fade_start to full
        height at fade_start + fade_length (default: level ground under the whole car at the
        start, X < 2 m, the full profile from X = 5 m)
    """

    iso_class: str = "B"
    seed: int = 0
    length: float = 409.6
    dx: float = 0.05
    n_min: float = 0.011
    n_max: float = 2.83
    waviness: float = WAVINESS
    gd0: float | None = None
    track_correlation: float = 0.0
    fade_start: float = 2.0
    fade_length: float = 3.0

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        if not isinstance(self.iso_class, str) or self.iso_class.upper() not in ISO_CLASSES:
            raise ConfigError(
                f"RoadProfile.iso_class {self.iso_class!r}: not an ISO 8608 road class; valid: {', '.join(ISO_CLASSES)}"
            )
        set_(self, "iso_class", self.iso_class.upper())
        if (
            isinstance(self.seed, bool)
            or not isinstance(self.seed, (int, np.integer))
            or self.seed < 0
        ):
            raise ConfigError(f"RoadProfile.seed must be an int >= 0, got {self.seed!r}")
        set_(self, "seed", int(self.seed))
        for name in ("length", "dx", "n_min", "n_max", "waviness", "fade_length"):
            set_(self, name, _num(self, name, getattr(self, name), positive=True))
        set_(self, "fade_start", _num(self, "fade_start", self.fade_start))
        if self.gd0 is not None:
            set_(self, "gd0", _num(self, "gd0", self.gd0, positive=True))
        n = self.n_points
        if not (64 <= n <= R.MAX_PROFILE_POINTS):
            raise ConfigError(
                f"RoadProfile.length / dx gives {n} grid points; need 64..{R.MAX_PROFILE_POINTS}"
            )
        if abs(n * self.dx - self.length) > 1e-9 * self.length:
            raise ConfigError(
                f"RoadProfile.length ({self.length} m) must be a whole number of dx ({self.dx} m)"
            )
        if not self.n_min < self.n_max:
            raise ConfigError("RoadProfile.n_min must be below n_max")
        if self.n_max > 0.5 / self.dx:
            raise ConfigError(
                f"RoadProfile.n_max ({self.n_max} cycles/m) is above the grid's Nyquist "
                f"frequency 1/(2 dx) = {0.5 / self.dx:g}"
            )
        if self.n_min < 1.0 / self.length:
            raise ConfigError(
                f"RoadProfile.n_min ({self.n_min} cycles/m) is below the grid's lowest "
                f"frequency 1/length = {1.0 / self.length:g}; lengthen the grid"
            )
        c = self.track_correlation
        if isinstance(c, bool) or not isinstance(c, (int, float)) or not (0.0 <= c <= 1.0):
            raise ConfigError(f"RoadProfile.track_correlation must be in [0, 1], got {c!r}")
        set_(self, "track_correlation", float(c))

    @property
    def n_points(self) -> int:
        return int(round(self.length / self.dx))

    @property
    def gd_n0(self) -> float:
        """Gd(n0) [m^3] used."""
        return iso8608_gd0(self.iso_class) if self.gd0 is None else self.gd0

    def psd(self, n) -> np.ndarray:
        """The target displacement PSD Gd(n) [m^3] at spatial frequencies n [cycles/m]."""
        n = np.asarray(n, dtype=float)
        return self.gd_n0 * (n / N0) ** (-self.waviness)

    def tracks(self) -> np.ndarray:
        """The two height tracks (2, n_points) [m, up positive] on X = k dx (left, right),
        before the fade-in."""
        rng = np.random.default_rng(self.seed)
        n = self.n_points
        L = self.length
        k = np.arange(n // 2 + 1)
        freq = k / L
        band = (freq >= self.n_min) & (freq <= self.n_max)
        amp = np.zeros(k.size)
        amp[band] = np.sqrt(2.0 * self.psd(freq[band]) / L)  # sqrt(2 Gd dn), dn = 1/L

        def one():
            phase = rng.uniform(0.0, 2.0 * math.pi, k.size)
            spec = amp * np.exp(1j * phase) * (n / 2.0)  # irfft of a cosine sum
            return np.fft.irfft(spec, n)

        left = one()
        other = one()
        c = self.track_correlation
        right = c * left + math.sqrt(max(0.0, 1.0 - c * c)) * other
        return np.vstack([left, right])

    def height(self, X, track: int = 0) -> np.ndarray:
        """Road height [m] at global X of ``track`` (0 left, 1 right), with the fade-in: the
        same rule as the kernel (linear interpolation, periodic)."""
        tr = self.tracks()[track]
        X = np.asarray(X, dtype=float)
        xp = np.arange(self.n_points + 1) * self.dx
        fp = np.append(tr, tr[0])
        g = np.interp(np.mod(X, self.length), xp, fp)
        f = np.clip((X - self.fade_start) / self.fade_length, 0.0, 1.0)
        return f * g


def load_friction_map(path) -> FrictionMap:
    """A FrictionMap from a YAML file (strict: an unknown key names the closest valid one)."""
    from abs_gym.params.loading import load

    return load(FrictionMap, path)


def road_profile(value) -> RoadProfile | None:
    """``None`` / ``"flat"`` -> None; a class letter ``"A".."H"`` -> RoadProfile(class, seed 0);
    a RoadProfile as it is; a mapping -> RoadProfile(**mapping)."""
    if value is None or (isinstance(value, str) and value.lower() in ("flat", "none", "")):
        return None
    if isinstance(value, RoadProfile):
        return value
    if isinstance(value, str):
        return RoadProfile(iso_class=value)
    if isinstance(value, dict):
        from abs_gym.params.loading import from_mapping

        return from_mapping(RoadProfile, value, "road")
    raise ConfigError(
        f"road must be None/'flat', an ISO 8608 class letter ({', '.join(ISO_CLASSES)}), "
        f"a RoadProfile or a mapping of its fields, got {value!r}"
    )


def pack_road(
    fmap: FrictionMap | None,
    multipliers: Sequence[tuple[np.ndarray, np.ndarray]] | None,
    profile: RoadProfile | None,
    n_profile: int | None = None,
) -> np.ndarray:
    """The packed ``road`` array (layout :mod:`abs_gym.physics.road`).

    ``fmap`` None or ``"uniform"``: kind 0 (the row settings' multipliers are used, bit for bit
    the uniform-surface path). ``multipliers[k]`` = (mu_x[4], mu_y[4]) of region k of
    ``fmap.regions`` at the static wheel loads. ``profile`` None: flat road. ``n_profile``
    (>= the profile's points) pads the array so that rows of a batch share one width.
    """
    npts = 0 if profile is None else profile.n_points
    width = R.R_HEADER + 2 * max(npts, 0 if n_profile is None else int(n_profile))
    road = np.zeros(width)
    if fmap is not None and fmap.kind != "uniform":
        regions = fmap.regions
        if multipliers is None or len(multipliers) != len(regions):
            raise ConfigError("pack_road: one (mu_x, mu_y) pair per region of the map is needed")
        road[R.R_KIND] = R.KIND_CHECKER if fmap.kind == "checkerboard" else R.KIND_RECT
        road[R.R_NREG] = len(regions)
        for k, (mx, my) in enumerate(multipliers):
            base = R.R_MU + k * R.MU_STRIDE
            road[base : base + 4] = mx
            road[base + 4 : base + 8] = my
            road[R.R_MU_VAL + k] = regions[k]
        big = R.BIG
        rects = []
        if fmap.kind == "split":
            rects = [(-big, big, -big, fmap.y0, 1)]
        elif fmap.kind == "jump":
            rects = [(fmap.x0, big, -big, big, 1)]
        elif fmap.kind == "patches":
            rects = [
                (max(p[0], -big), min(p[1], big), max(p[2], -big), min(p[3], big), j + 1)
                for j, p in enumerate(fmap.patches)
            ]
        road[R.R_NPATCH] = len(rects)
        for j, rc in enumerate(rects):
            road[R.R_PATCH + j * R.PATCH_STRIDE : R.R_PATCH + (j + 1) * R.PATCH_STRIDE] = rc
        road[R.R_CHK_CX] = fmap.cell_x
        road[R.R_CHK_CY] = fmap.cell_y
        road[R.R_CHK_X0] = fmap.x0
        road[R.R_CHK_Y0] = fmap.y0
    if profile is not None:
        road[R.R_PROF_N] = npts
        road[R.R_PROF_DX] = profile.dx
        road[R.R_FADE_X0] = profile.fade_start
        road[R.R_FADE_LEN] = profile.fade_length
        tr = profile.tracks()
        stride = (width - R.R_HEADER) // 2
        road[R.R_HEADER : R.R_HEADER + npts] = tr[0]
        road[R.R_HEADER + stride : R.R_HEADER + stride + npts] = tr[1]
        road[R.R_PROF_STRIDE] = stride
    return road


FLAT_ROAD = None
"""``road=None``: the flat road (``pack_road(None, None, None)``)."""
