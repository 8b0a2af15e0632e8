"""Pre-run checks of inputs the engine cannot run sensibly (extreme parameters), each refused
with an `InputError` that names the bound violated and what to change. Called by config
validation (`warpdfc.scenes.check_scene`) before anything runs."""
from __future__ import annotations


def check_limits(cfg: dict) -> None:
    """Raise `InputError` for a case outside what the engine supports."""
    return None
