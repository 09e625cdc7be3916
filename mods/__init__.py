"""Example mods for Arakne (see docs/writing-a-mod.md).

Use one by path (``arakne sim playground --mod mods/footprints.py``) or by
dotted name (``arakne sim playground --mod arakne.mods.footprints``):

footprints  marks where feet land (Footprint entities that fade), per-entity esper style
wander      random targets for roaming spiders, seeded, batched numpy
wave_gait   replaces ``gait`` with a back-to-front wave, one leg per side in the air
stats       per-frame walking statistics, printed at exit
"""
