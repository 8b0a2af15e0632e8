"""The contact kernels' compile-time specialisation (`warpdfc.engine.contact.ContactFlags`): one
set of functions per flags value, made once, and a distinct compiled module wherever a flag
changes the code. The functions are not named after their flags, so this is what keeps two
specialisations from sharing a cached binary."""
from __future__ import annotations

import dataclasses

import pytest

#: One value of every flag that differs from the defaults (all off, one wall contact).
FLIPPED = {"history": True, "all_contacts": True, "build_up": True, "rest_strain": True, "rolling": True,
           "thixotropy": True, "yield_bridge": True, "spin": True, "insertion": True, "track_energy": True,
           "implicit": True, "box_faces": 6, "series_log": False}


def test_every_flag_is_covered():
    from warpdfc.engine.contact import ContactFlags

    assert set(FLIPPED) == {f.name for f in dataclasses.fields(ContactFlags)}


def test_functions_are_made_once_per_flags_value():
    from warpdfc.engine.contact import ContactFlags, contact_funcs

    base = ContactFlags()
    assert contact_funcs(base) is contact_funcs(ContactFlags())
    other = contact_funcs(dataclasses.replace(base, build_up=True))
    assert other is not contact_funcs(base)
    for mine, theirs in zip(contact_funcs(base), other):
        assert mine is not theirs and mine.native_func != theirs.native_func


@pytest.mark.parametrize("flag", sorted(FLIPPED))
def test_each_flag_gives_a_module_of_its_own(flag):
    """The pair kernel (walls inside, so that every flag reaches its code) and the wall kernel
    of flags that differ in one flag hash differently, so Warp compiles and caches each."""
    from warpdfc.engine.contact import ContactFlags
    from warpdfc.engine.kernels_contact import pair_kernel, wall_kernel

    base = ContactFlags(history=True)
    flipped = dataclasses.replace(base, **{flag: FLIPPED[flag] if flag != "history" else False})
    a = pair_kernel(base, half=True, walls_in_pair=True)
    b = pair_kernel(flipped, half=True, walls_in_pair=True)
    assert a is not b and a.module.hash_module() != b.module.hash_module()
    if flag != "all_contacts":  # the wall contacts keep every contact's history anyway
        assert wall_kernel(base).module.hash_module() != wall_kernel(flipped).module.hash_module()

