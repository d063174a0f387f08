"""Embedded stand-in for the MREO recordings: what the PR2 fingertip recorded per touch.

Physics (SIMULATOR.md), vectorised over touches:
- heat: the 55 C sensor (lumped heat capacity, heater power frozen at contact) touches the
  object through a contact conductance h_c over a Hertz-limited area; the object is a
  layered 1-D slab (coating, wall, what lies behind), solved exactly by eigen-decomposition
  of the linear network, so every touch costs one small batched `eigh`;
- force: the arm's commanded indentation (approach ramp at 5-10 cm/s, 1 cm more over 0.5 s,
  hold) through the series stiffness of arm, holder and contact, a 2nd-order response
  (overshoot), creep, an impact spike, and the two-taxel split by contact offset;
- microphone: an impact pulse exciting damped modes (frequencies from shape, E and rho;
  decay from the loss factor), on top of motor noise, mains hum and DC residue;
- nuisance: per object (variant, size, wall, curvature, contact quality, holder, sensor
  session) and per touch (speed, area, reheat drift, hit point, noise).
Everything is sampled like the rig: force 25 Hz, temperature 100 Hz, microphone ~35 kHz
with irregular host time stamps; the contact time (detection) is known.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
from scipy.special import ndtr
from threadpoolctl import threadpool_limits

from .materials import MATERIALS, OBJECT_SPECS, OBJECTS, SUBSTANCES, ObjectSpec

# Rig constants (SIMULATOR.md sections 0-4).
FORCE_HZ = 25.0
TEMPERATURE_HZ = 100.0
MIC_HZ = 35_000.0
RECORD_SECONDS = 5.2  # force/temperature recording length; contact at 0.6-0.9 s
MIC_HALF_SPAN = 0.53  # microphone recorded from contact - 0.53 s (covers a 1 s window)
T_SET = 55.0  # heater set point, C
C_SENSOR = 0.05  # J/K
G_AMBIENT = 0.01  # W/K
A_PAD = 12e-6  # thermistor contact area cap, m^2
E_PAD = 3e6  # finger pad effective modulus, Pa
M_EFF = 0.3  # kg, effective moving mass of the fingertip chain
MIC_FULL_SCALE = 2048.0
_GRID = 5e-6 * 1.35 ** np.arange(28)  # geometric slab grid: 5 um first cell, ~6 cm deep
_MODE_RATIOS = {
    "shell": (1.0, 2.83, 5.42, 8.77),
    "plate": (1.0, 1.6, 2.7, 3.9),
    "solid": (1.0, 2.76, 5.40, 8.93),
    "textile": (1.0, 0.0, 0.0, 0.0),
}
_CHUNK = 256  # touches per microphone chunk (bounds the float32 temporaries)


@dataclass
class RawRecordings:
    """Per-touch time-stamped signals, as the rig recorded them (n touches)."""

    material: np.ndarray  # int64[n], index into MATERIALS
    object: np.ndarray  # str[n]
    touch: np.ndarray  # int64[n], touch index within its object
    force_time: np.ndarray  # float64[n, Tf], s
    force0: np.ndarray  # float32[n, Tf], N (taxel 3)
    force1: np.ndarray  # float32[n, Tf], N (taxel 4)
    temperature_time: np.ndarray  # float64[n, Tt], s
    temperature: np.ndarray  # float32[n, Tt], C
    contact_time_stamps: np.ndarray  # float32[n, Tm], s, irregular ~35 kHz
    contact: np.ndarray  # float32[n, Tm], microphone counts
    contact_at: np.ndarray  # float64[n], detected contact time, s
    seed: int
    objects_per_material: int
    touches_per_object: int

    def __len__(self) -> int:
        return len(self.material)

    def fingerprint(self) -> str:
        """Stable id of this simulation: the simulator's code, seed and size (the output is
        a deterministic function of those, so hashing 2 GB of signals is unnecessary)."""
        return simulation_key(self.seed, self.objects_per_material, self.touches_per_object)


def code_version() -> str:
    """Hash of the simulator's own source, so a changed physics invalidates caches."""
    h = hashlib.sha256()
    for name in ("simulator.py", "materials.py"):
        h.update((Path(__file__).parent / name).read_bytes())
    return h.hexdigest()[:16]


def simulation_key(seed: int, objects_per_material: int, touches_per_object: int) -> str:
    text = f"sim:{code_version()}:{seed}:{objects_per_material}:{touches_per_object}"
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def select_objects(objects_per_material: int) -> list[ObjectSpec]:
    """The first `objects_per_material` objects of each material, in label order."""
    if not 1 <= objects_per_material <= 12:
        raise ValueError(
            f"objects_per_material={objects_per_material}: the simulator has 12 objects per "
            "material; choose 1-12."
        )
    return [OBJECT_SPECS[name] for m in MATERIALS for name in OBJECTS[m][:objects_per_material]]


def _loguniform(rng, lo, hi, size=None):
    return np.exp(rng.uniform(np.log(lo), np.log(hi), size))


def _object_params(specs: list[ObjectSpec], rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Per-object physical parameters with the object-level nuisance drawn from `rng`."""
    n = len(specs)
    sub = [SUBSTANCES[s.body] for s in specs]
    shape = np.array([s.shape for s in specs])
    textile = shape == "textile"
    filled = np.array([s.filled for s in specs])
    E = np.array([b.E for b in sub])
    rho = np.array([b.rho for b in sub]) * rng.uniform(0.95, 1.05, n)
    k = np.array([b.k for b in sub]) * _loguniform(rng, 0.92, 1.09, n)
    c = np.array([b.c for b in sub])
    wall = np.array([s.wall for s in specs]) * rng.uniform(0.75, 1.3, n)
    size = np.array([s.size for s in specs]) * rng.uniform(0.85, 1.15, n)
    radius = np.array([s.radius for s in specs]) * rng.uniform(0.85, 1.15, n)
    eta_lo = np.array([b.eta[0] for b in sub])
    eta_hi = np.array([b.eta[1] for b in sub])
    eta = np.exp(rng.uniform(np.log(eta_lo), np.log(eta_hi)))
    p: dict[str, np.ndarray] = dict(k=k, rho=rho, c=c, wall=wall, size=size, radius=radius)
    p["backing"] = np.array([s.backing for s in specs])
    p["coating"] = np.array([s.coating or "" for s in specs])
    p["coating_thickness"] = np.array([s.coating_thickness for s in specs]) * rng.uniform(
        0.6, 1.6, n)
    # contact conductance (SIMULATOR 2: 500-8000 W/m2K) set by surface finish and hardness:
    # smooth hard surfaces (metal, glass, glaze) conduct best, rough or matte ones least
    smooth = (E > 20e9) & ((p["coating"] == "") | (p["coating"] == "glaze"))
    smooth &= np.array([s.body != "terracotta" for s in specs])
    rough = (E > 5e9) & ~smooth
    vitreous = smooth & (E < 100e9) & (k < 5)  # glass and glaze: the smoothest of all
    lo = np.select([textile, vitreous, smooth, rough], [1500, 5000, 2000, 500], 1000)
    hi = np.select([textile, vitreous, smooth, rough], [5000, 8000, 8000, 3000], 5000)
    p["h_c"] = _loguniform(rng, lo, hi)
    # contact chain (SIMULATOR 3): arm and holder 1000-2000 N/m, contact from wall bending
    k_bend = 20.0 * E * wall**3 / size**2
    k_c = np.where(textile, rng.uniform(300, 1000, n), np.clip(k_bend, 300, 2e5))
    k_c = np.where(filled, np.maximum(k_c * 5, 3000), k_c) * _loguniform(rng, 0.7, 1.4, n)
    K_holder = rng.uniform(1000, 2000, n)  # how firmly the other gripper holds it
    p["K_obj"] = 1.0 / (1.0 / K_holder + 1.0 / k_c)  # the arm's own stiffness varies per touch
    # moving mass: fingertip chain plus the part of the object and holder that moves with it
    area_m2 = np.where(shape == "shell", 2 * np.pi * size * 2.5 * size + np.pi * size**2,
                       size**2)
    mass = np.where(textile, 0.1, rho * wall * area_m2)
    p["m_eff"] = M_EFF + 0.5 * np.clip(mass, 0.02, 1.5)
    stiff = np.log10(k_c / 300) / np.log10(2e5 / 300)
    p["zeta"] = np.clip(0.55 + 0.35 * (1 - stiff) + rng.normal(0, 0.04, n), 0.45, 0.97)
    creep_lo = np.select([textile, E < 5e9, E < 20e9], [-0.15, -0.10, -0.05], -0.01)
    creep_hi = np.select([textile, E < 5e9, E < 20e9], [-0.08, -0.04, -0.01], 0.02)
    p["creep"] = rng.uniform(creep_lo, creep_hi)
    p["creep_tau"] = rng.uniform(0.5, 2.0, n)
    p["hardness"] = np.where(textile, 0.3, np.clip(k_c / 2e4, 0.4, 1.0))
    curved = np.isfinite(radius) & (radius < 0.08)
    p["curved"] = curved
    # where the fingertip lands is set by how the object sits in the holder: a per-object
    # offset (N(0, 1.5 mm) flat, U(+-6 mm) on rims and small radii) plus per-touch scatter
    p["offset_mean"] = np.where(curved, rng.uniform(-6e-3, 6e-3, n), rng.normal(0, 1.5e-3, n))
    # vibration (SIMULATOR 4)
    nu = 0.3
    Ew = np.where(textile, 1.0, E)
    f_shell = (wall / size**2) * np.sqrt(Ew / (12 * rho * (1 - nu**2))) * 2.683 / (2 * np.pi)
    f_plate = 0.75 * (wall / size**2) * np.sqrt(Ew / rho)
    f0 = np.where(shape == "shell", f_shell, f_plate)
    f0 = np.where(textile, rng.uniform(40, 100, n), f0)
    f0 = np.where(filled, f0 / 1.8, f0) * rng.uniform(0.9, 1.1, n)
    p["f0"] = np.clip(f0, 40.0, 15000.0)
    p["ratios"] = np.array([_MODE_RATIOS[s] for s in shape])
    p["eta"] = np.where(textile, 0.5, np.where(filled, eta * 4, eta))
    E_eff = np.where(textile, 1e6, E)
    tp = 2e-3 * (70e9 / E_eff) ** 0.25 * np.where(filled, 1.5, 1.0)
    p["pulse"] = np.clip(tp * rng.uniform(0.8, 1.25, n), 1e-3, 20e-3)
    amp = 1200.0 * (E_eff / 70e9) ** 0.25 * np.where(filled, 0.3, 1.0)
    p["mic_amp"] = np.where(textile, _loguniform(rng, 3, 30, n), amp * _loguniform(rng, 0.5, 2, n))
    # sensor sessions (SIMULATOR 5)
    p["T_amb"] = rng.uniform(22, 24, n)
    p["reheat"] = rng.uniform(0.5, 2.0, n)
    p["rail_noise"] = rng.uniform(0.05, 0.2, n)
    p["taxel_noise"] = rng.uniform(0.02, 0.05, n)
    p["taxel_drift"] = rng.uniform(0.05, 0.2, n) / 4.0 * rng.choice([-1, 1], n)  # N/s
    p["motor_noise"] = rng.uniform(5, 30, n)
    p["hum"] = rng.uniform(0, 10, n)
    p["dc"] = rng.uniform(-20, 20, n)
    return p


def _ramp_response(tau: np.ndarray, omega: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """Unit-ramp response of an underdamped 2nd-order low-pass (0 before tau = 0)."""
    t = np.maximum(tau, 0.0)
    wd = omega * np.sqrt(1 - zeta**2)
    decay = np.exp(-zeta * omega * t)
    r = t - 2 * zeta / omega + decay * (
        2 * zeta / omega * np.cos(wd * t) + (2 * zeta**2 - 1) / wd * np.sin(wd * t))
    return np.where(tau > 0, r, 0.0)


def _stamps(rng, n: int, count: int, hz: float, start: np.ndarray, jitter: float) -> np.ndarray:
    """Nominally regular time stamps with bounded jitter (stays strictly increasing)."""
    k = np.arange(count) / hz
    phase = rng.uniform(0, 1 / hz, (n, 1))
    jit = np.clip(rng.normal(0, jitter, (n, count)), -0.3 / hz, 0.3 / hz)
    return start[:, None] + phase + k[None, :] + jit


def _slab(p_obj, idx, area) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Layered slab per touch: conductivity k, volumetric heat capacity and lateral loss
    per node (lateral spreading only in walls thinner than the 4-s heat depth)."""
    dx = _GRID
    depth = np.cumsum(dx) - dx / 2
    ct = p_obj["coating_thickness"][idx][:, None]
    wall = p_obj["wall"][idx][:, None]
    has_coat = (p_obj["coating"][idx] != "")[:, None]
    ct = np.where(has_coat, ct, 0.0)
    in_coat = depth[None, :] < ct
    in_wall = ~in_coat & (depth[None, :] < ct + wall)
    kb, rcb = p_obj["k"][idx][:, None], (p_obj["rho"] * p_obj["c"])[idx][:, None]
    coat = np.array([SUBSTANCES[s or "air"] for s in p_obj["coating"][idx]])
    back = np.array([SUBSTANCES[s] for s in p_obj["backing"][idx]])
    kc = np.array([s.k for s in coat])[:, None]
    rcc = np.array([s.rho * s.c for s in coat])[:, None]
    kk = np.array([s.k for s in back])[:, None]
    rck = np.array([s.rho * s.c for s in back])[:, None]
    k = np.where(in_coat, kc, np.where(in_wall, kb, kk))
    rc = np.where(in_coat, rcc, np.where(in_wall, rcb, rck))
    heat_depth = 2 * np.sqrt(kb / rcb * 4.0)
    thin = wall < heat_depth
    r0 = np.sqrt(area / np.pi)[:, None]
    size = p_obj["size"][idx][:, None]
    g_lat = 2 * np.pi * kb * dx[None, :] / np.log(np.maximum(size / r0, 2.0)) / area[:, None]
    lat = np.where(in_wall & thin, g_lat, 0.0)
    return k, rc, lat


def _temperature(p_obj, idx, t_rel, T_obj, T_s0, T_amb, h_c, area) -> np.ndarray:
    """Sensor temperature after contact onset (t_rel >= 0), exact solution of the linear
    sensor + slab network M dT/dt = b - K T via symmetric eigen-decomposition."""
    n = len(idx)
    k, rc, lat = _slab(p_obj, idx, area)
    N = k.shape[1]
    dx = _GRID[None, :]
    g = 1.0 / (dx[:, :-1] / (2 * k[:, :-1]) + dx[:, 1:] / (2 * k[:, 1:]))  # node i - i+1
    g_deep = 2 * k[:, -1] / dx[0, -1]
    Ga = G_AMBIENT / area
    K = np.zeros((n, N + 1, N + 1))
    ar = np.arange(N + 1)
    diag = np.zeros((n, N + 1))
    diag[:, 0] = Ga + h_c
    diag[:, 1] += h_c
    diag[:, 1:-1] += g
    diag[:, 2:] += g
    diag[:, 1:] += lat
    diag[:, -1] += g_deep
    K[:, ar, ar] = diag
    K[:, 0, 1] = K[:, 1, 0] = -h_c
    K[:, ar[1:-1], ar[2:]] = -g
    K[:, ar[2:], ar[1:-1]] = -g
    b = np.zeros((n, N + 1))
    P = G_AMBIENT * (T_s0 - T_amb)  # heater power frozen at contact
    b[:, 0] = (P + G_AMBIENT * T_amb) / area
    b[:, 1:] = lat * T_obj[:, None]
    b[:, -1] += g_deep * T_obj
    M = np.concatenate([(C_SENSOR / area)[:, None], rc * dx], axis=1)
    T_inf = np.linalg.solve(K, b[..., None])[..., 0]
    s = 1.0 / np.sqrt(M)
    with threadpool_limits(1):  # LAPACK threads only add overhead on 29x29 matrices
        lam, U = np.linalg.eigh(K * s[:, :, None] * s[:, None, :])
    T0 = np.concatenate([T_s0[:, None], np.repeat(T_obj[:, None], N, 1)], axis=1)
    coef = np.einsum("nij,ni->nj", U, (T0 - T_inf) / s)  # U^T M^1/2 u0
    w = s[:, 0:1] * U[:, 0, :] * coef  # sensor row of M^-1/2 U
    t = np.maximum(t_rel, 0.0)
    out = T_inf[:, 0:1] + np.einsum("nj,ntj->nt", w, np.exp(-lam[:, None, :] * t[:, :, None]))
    return out


def _microphone(p: dict, contact_at: np.ndarray, rng: np.random.Generator):
    """Contact-mic counts at irregular host time stamps, chunk by chunk with in-place float32
    arithmetic (the recording is ~38k samples a touch; fresh temporaries would dominate).
    Motor noise and stamp jitter are slices at random offsets of one shared bank, which is
    as random per touch as fresh draws and an order of magnitude cheaper."""
    n = len(contact_at)
    Tm = int(np.ceil(2 * MIC_HALF_SPAN * (MIC_HZ + 500) * 1.01))
    bank_n = 1 << 22
    noise_bank = rng.standard_normal(bank_n, dtype=np.float32)
    jitter_bank = rng.uniform(-0.3, 0.3, bank_n).astype(np.float32)
    offsets = rng.integers(0, bank_n - Tm, (n, 2))
    noise_view = np.lib.stride_tricks.sliding_window_view(noise_bank, Tm)
    jitter_view = np.lib.stride_tricks.sliding_window_view(jitter_bank, Tm)
    stamps = np.empty((n, Tm), np.float32)
    out = np.empty((n, Tm), np.float32)
    k = np.arange(Tm, dtype=np.float32)
    # the first samples precede every possible onset (latency <= 0.1 s): no modes there
    j0 = int((MIC_HALF_SPAN - 0.11) * (MIC_HZ - 500) * 0.7)
    two_pi = np.float32(2 * np.pi)
    f32 = lambda a: np.asarray(a, np.float32)[:, None]  # noqa: E731
    for lo in range(0, n, _CHUNK):
        sl = slice(lo, min(lo + _CHUNK, n))
        dt = f32(1.0 / p["rate"][sl])
        tc = (k[None, :] + jitter_view[offsets[sl, 0]]) * dt - np.float32(MIC_HALF_SPAN)
        y = noise_view[offsets[sl, 1]]
        y *= f32(p["noise"][sl])
        tau = tc[:, j0:] + f32(p["latency"][sl])
        np.maximum(tau, 0, out=tau)  # sin(0) = 0: every mode starts at the onset
        a = np.empty_like(tau)
        b = np.empty_like(tau)
        for i in range(4):
            np.multiply(tau, f32(-np.pi * p["f"][sl, i] * p["eta"][sl, i]), out=a)
            np.maximum(a, np.float32(-50), out=a)  # keeps float32 out of slow denormals
            np.exp(a, out=a)
            np.multiply(tau, two_pi * f32(p["f"][sl, i]), out=b)
            np.sin(b, out=b)
            a *= b
            a *= f32(p["A"][sl, i])
            y[:, j0:] += a
        np.multiply(tau, f32(np.pi / p["pulse"][sl]), out=a)
        np.minimum(a, np.float32(np.pi), out=a)
        np.sin(a, out=a)
        a *= f32(p["thump"][sl])
        y[:, j0:] += a
        st = tc + f32(contact_at[sl])
        h = np.sin(st * np.float32(2 * np.pi * 60) + f32(p["hum_phase"][sl]))
        # 60 Hz plus its 3rd harmonic at a third: h + (3h - 4h^3)/3 = 2h - 4/3 h^3
        h3 = h * h
        h3 *= np.float32(-4 / 3)
        h3 += np.float32(2)
        h3 *= h
        h3 *= f32(p["hum"][sl])
        y += h3
        y += f32(p["dc"][sl])
        np.clip(y, -MIC_FULL_SCALE, MIC_FULL_SCALE - 1, out=y)
        np.round(y, out=out[sl])
        stamps[sl] = st
    if np.any(stamps[:, -1] < contact_at + 0.5) or np.any(stamps[:, j0] > contact_at - 0.11):
        raise AssertionError("microphone recording does not cover contact +- 0.5 s")
    return stamps, out


def simulate(objects_per_material: int = 12, touches_per_object: int = 100,
             seed: int = 0) -> RawRecordings:
    """Simulate `6 * objects_per_material * touches_per_object` touches, deterministic in
    `seed` (same arguments -> bit-identical recordings)."""
    if touches_per_object < 1:
        raise ValueError(f"touches_per_object={touches_per_object}: need at least 1.")
    specs = select_objects(objects_per_material)
    ss = np.random.SeedSequence(seed)
    obj_ss, touch_ss, mic_ss = ss.spawn(3)
    rng_o = np.random.default_rng(obj_ss)
    rng = np.random.default_rng(touch_ss)
    po = _object_params(specs, rng_o)
    n_obj, T = len(specs), touches_per_object
    n = n_obj * T
    idx = np.repeat(np.arange(n_obj), T)
    touch = np.tile(np.arange(T), n_obj)
    material = np.array([MATERIALS.index(s.material) for s in specs])[idx]
    names = np.array([s.name for s in specs])[idx]

    # --- per-touch nuisance
    v = rng.uniform(0.05, 0.10, n)  # approach speed, m/s
    K_arm = rng.uniform(1200, 1800, n)  # joint gains over the arm's posture (SIMULATOR 3)
    K_s = 1.0 / (1.0 / K_arm + 1.0 / po["K_obj"][idx])
    omega = np.sqrt(K_s / po["m_eff"][idx])
    zeta = po["zeta"][idx]
    curved = po["curved"][idx]
    offset = po["offset_mean"][idx] + rng.normal(0, 0.35e-3, n) * np.where(curved, 2.0, 1.0)
    loss = np.clip((np.abs(offset) - 3.5e-3) / 7e-3, 0, 0.5)
    R = po["radius"][idx]
    F_nom = K_s * 0.0115
    a_hertz = np.cbrt(3 * F_nom * np.minimum(R, 1.0) / (4 * E_PAD))
    sigma = np.minimum(a_hertz, 3e-3)
    frac0 = ndtr(-offset / sigma)  # share of the force on taxel 3
    max_frac = np.maximum(frac0, 1 - frac0) * (1 - loss)
    latency = np.clip(1.0 / (K_s * v * max_frac), 0.005, 0.08) + rng.uniform(0, 0.02, n)
    contact_at = rng.uniform(0.6, 0.9, n)
    onset = contact_at - latency

    # --- force, 25 Hz
    Tf = int(RECORD_SECONDS * FORCE_HZ)
    force_time = _stamps(rng, n, Tf, FORCE_HZ, np.zeros(n), 2e-3)
    tf = force_time
    x = (v[:, None] * _ramp_response(tf - onset[:, None], omega[:, None], zeta[:, None])
         + (0.02 - v)[:, None] * _ramp_response(tf - contact_at[:, None], omega[:, None],
                                                zeta[:, None])
         - 0.02 * _ramp_response(tf - contact_at[:, None] - 0.5, omega[:, None], zeta[:, None]))
    creep = po["creep"][idx] + rng.normal(0, 0.01, n)
    since = np.maximum(tf - contact_at[:, None], 0.0)
    F = K_s[:, None] * x * (1 + creep[:, None] * (1 - np.exp(-since / po["creep_tau"][idx, None])))
    t_imp = 0.019 * rng.uniform(0.8, 1.25, n)
    F_imp = 4.0 * (v / 0.075) ** 1.2 * po["hardness"][idx]
    ph = (tf - onset[:, None]) / t_imp[:, None]
    F = F + np.where((ph > 0) & (ph < 1), F_imp[:, None] * np.sin(np.pi * np.clip(ph, 0, 1)), 0)
    F = F * (1 - loss)[:, None]
    forces = []
    for share in (frac0, 1 - frac0):
        sig = F * share[:, None] + rng.normal(0, 0.03, (n, 1))
        sig = sig + po["taxel_drift"][idx, None] * tf
        sig = sig + rng.normal(0, 1, (n, Tf)) * po["taxel_noise"][idx, None]
        forces.append((np.round(sig * 600) / 600).astype(np.float32))

    # --- temperature, 100 Hz
    Tt = int(RECORD_SECONDS * TEMPERATURE_HZ)
    temperature_time = _stamps(rng, n, Tt, TEMPERATURE_HZ, np.zeros(n), 1e-3)
    T_amb = po["T_amb"][idx] + rng.normal(0, 0.3, n)
    T_obj = T_amb + po["reheat"][idx] * (1 - np.exp(-touch / 25.0)) + rng.normal(0, 0.2, n)
    T_s0 = T_SET + np.clip(rng.normal(0, 0.2, n), -0.5, 0.5)
    h_c = po["h_c"][idx] * np.exp(rng.normal(0, 0.3, n))
    area = np.minimum(A_PAD, np.pi * np.cbrt(3 * F_nom * np.minimum(R, 1.0) / (4 * E_PAD)) ** 2)
    area = area * rng.uniform(0.35, 1.0, n)
    t_rel = temperature_time - onset[:, None]
    temp = np.empty((n, Tt))
    for lo in range(0, n, 1024):  # bounded [chunk, Tt, nodes] temporaries
        sl = slice(lo, lo + 1024)
        temp[sl] = _temperature(po, idx[sl], t_rel[sl], T_obj[sl], T_s0[sl], T_amb[sl],
                                h_c[sl], area[sl])
    ripple = rng.uniform(0, 0.2, n)[:, None] * np.sin(
        2 * np.pi * temperature_time / 2.0 + rng.uniform(0, 2 * np.pi, (n, 1)))
    temp = np.where(t_rel < 0, T_s0[:, None] + ripple, temp)
    temp = temp + rng.normal(0, 1, (n, Tt)) * po["rail_noise"][idx, None]
    temperature = (np.round(temp / 0.015) * 0.015).astype(np.float32)

    # --- microphone, ~35 kHz irregular stamps
    ratios = po["ratios"][idx]
    f = po["f0"][idx, None] * ratios * (1 + rng.normal(0, 0.015, (n, 4)))
    eta = po["eta"][idx, None] * _loguniform(rng, 0.7, 1.4, (n, 4))
    pulse = po["pulse"][idx] * rng.uniform(0.8, 1.25, n)
    hit = rng.uniform(0, 1, (n, 1))
    weights = (0.3 + np.abs(np.cos(np.pi * np.arange(1, 5) * hit))) / np.sqrt(np.arange(1, 5))
    # glancing or damped hits happen: the excitation varies over an order of magnitude
    amp = po["mic_amp"][idx] * _loguniform(rng, 0.15, 1.5, n) * (v / 0.075) ** 1.2
    A = amp[:, None] * weights / (1 + (f * pulse[:, None]) ** 2)
    A = np.where((ratios > 0) & (f < 15000), A, 0.0)
    mic = dict(rate=rng.uniform(MIC_HZ - 500, MIC_HZ + 500, n), f=f, eta=eta, A=A,
               pulse=pulse, thump=0.3 * amp, hum_phase=rng.uniform(0, 2 * np.pi, n),
               latency=latency, noise=po["motor_noise"][idx] * rng.uniform(0.6, 1.6, n),
               hum=po["hum"][idx],
               dc=po["dc"][idx])
    mic_t, mic_y = _microphone(mic, contact_at, np.random.default_rng(mic_ss))
    return RawRecordings(
        material=material.astype(np.int64), object=names, touch=touch.astype(np.int64),
        force_time=force_time, force0=forces[0], force1=forces[1],
        temperature_time=temperature_time, temperature=temperature,
        contact_time_stamps=mic_t, contact=mic_y, contact_at=contact_at, seed=int(seed),
        objects_per_material=objects_per_material, touches_per_object=touches_per_object)


RAW_FIELDS = tuple(f.name for f in fields(RawRecordings))
