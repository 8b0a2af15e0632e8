"""Scenes, one `Scene` subclass per ``scene.kind`` (`base`: the class, `SceneSetup`, `Needs`):
``print`` (package `printing`), ``slump``, ``shear``, ``particles``, ``bed``; `registry` maps the
kinds to their classes and is what the layers above ask (`build`, `step_traits`, `schemas`)."""
