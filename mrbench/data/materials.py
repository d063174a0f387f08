"""The six materials and 72 named household objects of the simulated MREO set.

Each object is described by what a physicist would measure on it (body substance, shape,
size, wall, curvature at the touch point, what lies behind the wall, coating), not by the
signals it should produce: the simulator derives heat flow, force and vibration from these.
Look-alikes are deliberate (a thin PET bottle full of water is thermally close to glass; a
Teflon-coated pan is metal under a plastic skin; unglazed terracotta is close to wood) since
they are what makes leave-one-object-out harder than random folds. Numbers: SIMULATOR.md.
"""
from __future__ import annotations

from dataclasses import dataclass

MATERIALS: tuple[str, ...] = ("plastic", "glass", "fabric", "metal", "wood", "ceramic")


@dataclass(frozen=True)
class Substance:
    """Bulk properties: conductivity k (W/mK), density rho (kg/m3), heat capacity c (J/kgK),
    Young's modulus E (Pa, 0 for textiles) and the range of the effective loss factor eta
    with the holder."""

    k: float
    rho: float
    c: float
    E: float = 0.0
    eta: tuple[float, float] = (0.2, 0.4)

    @property
    def effusivity(self) -> float:
        return (self.k * self.rho * self.c) ** 0.5


SUBSTANCES: dict[str, Substance] = {
    # metals
    "aluminium": Substance(150.0, 2710, 896, 70e9, (5e-4, 3e-3)),
    "stainless": Substance(16.2, 7900, 500, 195e9, (5e-4, 3e-3)),
    "cast_iron": Substance(40.0, 7200, 420, 103e9, (3e-3, 1e-2)),
    "carbon_steel": Substance(50.0, 7850, 470, 200e9, (5e-4, 3e-3)),
    # plastics
    "pp": Substance(0.20, 905, 2000, 1.5e9, (0.02, 0.08)),
    "pet": Substance(0.20, 1360, 1000, 2.5e9, (0.02, 0.05)),
    "hdpe": Substance(0.45, 950, 1900, 1.0e9, (0.03, 0.08)),
    "abs": Substance(0.20, 1040, 1300, 2.9e9, (0.02, 0.05)),
    "acrylic": Substance(0.20, 1180, 1500, 3.0e9, (0.02, 0.04)),
    "ptfe": Substance(0.25, 2100, 1000, 0.5e9, (0.05, 0.1)),
    # woods
    "pine": Substance(0.12, 510, 1380, 9e9, (0.01, 0.03)),
    "oak": Substance(0.16, 720, 1255, 11e9, (0.01, 0.03)),
    "plywood": Substance(0.12, 545, 1215, 8e9, (0.01, 0.03)),
    "bamboo": Substance(0.17, 700, 1200, 15e9, (0.01, 0.03)),
    # glasses
    "soda_lime": Substance(0.9, 2500, 820, 66e9, (1e-3, 5e-3)),
    "borosilicate": Substance(1.1, 2230, 840, 63e9, (1e-3, 5e-3)),
    # ceramics
    "porcelain": Substance(1.5, 2400, 1050, 72e9, (1e-3, 5e-3)),
    "stoneware": Substance(1.6, 2500, 900, 60e9, (2e-3, 1e-2)),
    "earthenware": Substance(1.3, 2250, 900, 40e9, (5e-3, 2e-2)),
    "terracotta": Substance(0.7, 1900, 850, 25e9, (1e-2, 3e-2)),
    # textiles (E = 0: no ringing modes, only a thump)
    "cotton": Substance(0.07, 450, 1300),
    "denim": Substance(0.09, 550, 1300),
    "wool": Substance(0.04, 200, 1350),
    "fleece": Substance(0.035, 60, 1300),
    "polyester": Substance(0.05, 300, 1200),
    "linen": Substance(0.08, 500, 1300),
    # what lies behind walls, and thin coatings
    "water": Substance(0.6, 1000, 4180),
    "air": Substance(0.026, 1.2, 1005),
    "paint": Substance(0.2, 1200, 1500),
    "glaze": Substance(1.2, 2500, 820),
    "lacquer": Substance(0.2, 1200, 1500),
}


@dataclass(frozen=True)
class ObjectSpec:
    """One household object. `shape` picks the vibration model (shell: ring modes of a
    cup or jar, plate: bending of a board or pan, solid: a thick block, textile: no modes).
    Lengths in metres: `size` is the radius of a shell or the span of a plate, `wall` the
    body thickness under the finger, `radius` the curvature at the touch point."""

    name: str
    body: str
    shape: str
    size: float
    wall: float
    radius: float
    backing: str = "air"
    coating: str | None = None
    coating_thickness: float = 0.0

    @property
    def material(self) -> str:
        return self.name.split("_", 1)[0]

    @property
    def filled(self) -> bool:
        return self.backing == "water"


INF = float("inf")
_O = ObjectSpec

_OBJECTS: tuple[ObjectSpec, ...] = (
    # plastic: PP/PET/HDPE/ABS/acrylic; thin walls, one water-filled bottle (glass-like heat)
    _O("plastic_water_bottle_full", "pet", "shell", 0.033, 0.0003, 0.033, backing="water"),
    _O("plastic_storage_bin", "pp", "plate", 0.30, 0.002, INF),
    _O("plastic_cutting_board", "hdpe", "plate", 0.30, 0.010, INF, backing="abs"),
    _O("plastic_food_container", "pp", "shell", 0.06, 0.0008, 0.06),
    _O("plastic_cup", "pp", "shell", 0.04, 0.0006, 0.04),
    _O("plastic_bowl", "pp", "shell", 0.08, 0.0015, 0.08),
    _O("plastic_toy_block", "abs", "solid", 0.05, 0.020, INF),
    _O("plastic_acrylic_sheet", "acrylic", "plate", 0.25, 0.005, INF),
    _O("plastic_pill_bottle", "pp", "shell", 0.02, 0.0012, 0.02),
    _O("plastic_detergent_bottle", "hdpe", "shell", 0.05, 0.0010, 0.05, backing="water"),
    _O("plastic_clipboard", "abs", "plate", 0.25, 0.003, INF),
    _O("plastic_soda_bottle_empty", "pet", "shell", 0.045, 0.0003, 0.045),
    # glass: soda-lime and borosilicate, jars, bottles, plates; one water-filled jar
    _O("glass_wide_jar", "soda_lime", "shell", 0.05, 0.003, 0.05),
    _O("glass_tumbler", "soda_lime", "shell", 0.035, 0.003, 0.035),
    _O("glass_wine_bottle", "soda_lime", "shell", 0.04, 0.004, 0.04),
    _O("glass_vase", "soda_lime", "shell", 0.06, 0.005, 0.06),
    _O("glass_baking_dish", "borosilicate", "plate", 0.25, 0.005, INF),
    _O("glass_measuring_cup", "borosilicate", "shell", 0.05, 0.004, 0.05),
    _O("glass_mason_jar_full", "soda_lime", "shell", 0.045, 0.004, 0.045, backing="water"),
    _O("glass_bowl", "soda_lime", "shell", 0.09, 0.004, 0.09),
    _O("glass_candle_holder", "soda_lime", "solid", 0.04, 0.015, 0.04),
    _O("glass_picture_frame", "soda_lime", "plate", 0.20, 0.002, INF, backing="plywood"),
    _O("glass_beer_mug", "soda_lime", "shell", 0.04, 0.006, 0.04),
    _O("glass_cutting_board", "soda_lime", "plate", 0.30, 0.004, INF),
    # fabric: clothes and household textiles, folded to a few mm over the platter
    _O("fabric_khaki_shorts", "cotton", "textile", 0.3, 0.003, INF, backing="abs"),
    _O("fabric_denim_jeans", "denim", "textile", 0.3, 0.004, INF, backing="abs"),
    _O("fabric_wool_sweater", "wool", "textile", 0.3, 0.006, INF, backing="abs"),
    _O("fabric_fleece_blanket", "fleece", "textile", 0.3, 0.010, INF, backing="abs"),
    _O("fabric_cotton_tshirt", "cotton", "textile", 0.3, 0.002, INF, backing="abs"),
    _O("fabric_bath_towel", "cotton", "textile", 0.3, 0.008, INF, backing="abs"),
    _O("fabric_canvas_bag", "cotton", "textile", 0.3, 0.0015, INF, backing="abs"),
    _O("fabric_felt_pad", "wool", "textile", 0.2, 0.004, INF, backing="abs"),
    _O("fabric_oven_mitt", "cotton", "textile", 0.2, 0.012, INF, backing="abs"),
    _O("fabric_polyester_jacket", "polyester", "textile", 0.3, 0.003, INF, backing="abs"),
    _O("fabric_linen_napkin", "linen", "textile", 0.2, 0.001, INF, backing="abs"),
    _O("fabric_wool_sock", "wool", "textile", 0.1, 0.003, 0.03, backing="abs"),
    # metal: aluminium, steel, cast iron; a Teflon pan and painted tins (plastic-like skin)
    _O("metal_frying_pan_teflon", "aluminium", "plate", 0.24, 0.003, INF,
       coating="ptfe", coating_thickness=30e-6),
    _O("metal_aluminium_pot", "aluminium", "shell", 0.10, 0.002, 0.10),
    _O("metal_steel_mug", "stainless", "shell", 0.04, 0.0006, 0.04),
    _O("metal_cast_iron_skillet", "cast_iron", "plate", 0.25, 0.005, INF),
    _O("metal_baking_sheet", "aluminium", "plate", 0.35, 0.001, INF),
    _O("metal_soda_can", "aluminium", "shell", 0.033, 0.0001, 0.033,
       coating="paint", coating_thickness=15e-6),
    _O("metal_steel_bowl", "stainless", "shell", 0.10, 0.0008, 0.10),
    _O("metal_water_bottle", "stainless", "shell", 0.035, 0.0005, 0.035, backing="water"),
    _O("metal_painted_tin", "carbon_steel", "shell", 0.05, 0.0003, 0.05,
       coating="paint", coating_thickness=40e-6),
    _O("metal_foil_tray", "aluminium", "plate", 0.20, 0.0001, INF),
    _O("metal_steel_ladle", "stainless", "shell", 0.04, 0.0015, 0.04),
    _O("metal_toolbox", "carbon_steel", "plate", 0.35, 0.0008, INF,
       coating="paint", coating_thickness=60e-6),
    # wood: boards, bowls, utensils; a lacquered tray
    _O("wood_cutting_board", "bamboo", "plate", 0.30, 0.015, INF),
    _O("wood_salad_bowl", "oak", "shell", 0.10, 0.008, 0.10),
    _O("wood_spoon", "bamboo", "solid", 0.05, 0.006, 0.02),
    _O("wood_pine_board", "pine", "plate", 0.30, 0.020, INF),
    _O("wood_plywood_sheet", "plywood", "plate", 0.30, 0.006, INF),
    _O("wood_picture_frame", "pine", "solid", 0.20, 0.015, 0.05),
    _O("wood_jewelry_box", "oak", "plate", 0.12, 0.006, INF),
    _O("wood_oak_block", "oak", "solid", 0.08, 0.040, INF),
    _O("wood_lacquered_tray", "plywood", "plate", 0.30, 0.005, INF,
       coating="lacquer", coating_thickness=80e-6),
    _O("wood_rolling_pin", "oak", "solid", 0.15, 0.025, 0.025),
    _O("wood_coaster", "pine", "plate", 0.05, 0.005, INF),
    _O("wood_chopping_block", "oak", "solid", 0.20, 0.050, INF),
    # ceramic: glazed porcelain, stoneware, earthenware; unglazed terracotta (wood-like heat)
    _O("ceramic_mug", "porcelain", "shell", 0.04, 0.004, 0.04, coating="glaze",
       coating_thickness=100e-6),
    _O("ceramic_dinner_plate", "porcelain", "plate", 0.13, 0.005, INF, coating="glaze",
       coating_thickness=100e-6),
    _O("ceramic_bowl", "stoneware", "shell", 0.07, 0.006, 0.07, coating="glaze",
       coating_thickness=100e-6),
    _O("ceramic_flower_pot", "terracotta", "shell", 0.07, 0.008, 0.07),
    _O("ceramic_floor_tile", "stoneware", "plate", 0.15, 0.008, INF),
    _O("ceramic_teapot", "stoneware", "shell", 0.07, 0.005, 0.07, coating="glaze",
       coating_thickness=100e-6),
    _O("ceramic_vase", "earthenware", "shell", 0.05, 0.006, 0.05, coating="glaze",
       coating_thickness=100e-6),
    _O("ceramic_serving_dish", "stoneware", "plate", 0.20, 0.007, INF, coating="glaze",
       coating_thickness=100e-6),
    _O("ceramic_espresso_cup", "porcelain", "shell", 0.03, 0.004, 0.03, coating="glaze",
       coating_thickness=100e-6),
    _O("ceramic_ramekin", "stoneware", "shell", 0.045, 0.006, 0.045, coating="glaze",
       coating_thickness=100e-6),
    _O("ceramic_butter_dish", "earthenware", "plate", 0.10, 0.006, INF, coating="glaze",
       coating_thickness=100e-6),
    _O("ceramic_pie_dish", "stoneware", "plate", 0.13, 0.006, INF, coating="glaze",
       coating_thickness=100e-6),
)

OBJECT_SPECS: dict[str, ObjectSpec] = {o.name: o for o in _OBJECTS}
OBJECTS: dict[str, tuple[str, ...]] = {
    m: tuple(o.name for o in _OBJECTS if o.material == m) for m in MATERIALS
}


def _check() -> None:
    """Fail at import if the table drifts from the MREO design (6 x 12, known substances)."""
    for m in MATERIALS:
        assert len(OBJECTS[m]) == 12, (m, len(OBJECTS[m]))
    for o in _OBJECTS:
        assert o.material in MATERIALS, o.name
        assert o.shape in ("shell", "plate", "solid", "textile"), o.name
        for s in (o.body, o.backing, o.coating):
            assert s is None or s in SUBSTANCES, (o.name, s)


_check()
