"""A G-code reader: the subset slicers write for a printer, read into a `Toolpath` (m, s).

Accepted: G0/G1 (lines), G2/G3 (arcs in XY by I/J or R, helical with Z), G4 (dwell), G17, G20/G21,
G28 (home: a travel to the origin), G90/G91, G92, M82/M83, and commands that neither move nor
change the flow (temperatures, fans, motors off, messages). Anything else is refused with an
`InputError` naming ``<file>:<line>`` and the command. docs/toolpaths.md has the table and the rules.

Flow: G0 never extrudes. When the file's moves carry E values, a move extrudes ``dE * e_volume``
(m3) when dE > 0 and nothing otherwise (travel written as G1 without E, retractions). When no move
carries E, every G1/G2/G3 extrudes at the pump's rate (``volume`` None).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

from warpdfc.errors import InputError
from warpdfc.toolpath.path import LAYER_TOLERANCE, POINT_TOLERANCE, Dwell, Line, Toolpath, arc_through, \
    center_from_radius

MM, INCH = 1e-3, 0.0254
_NUMBER = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)")
_CHECKSUM = re.compile(r"\*\d+\s*$")

#: Commands that neither move nor change the flow; their words are not read.
IGNORED = {
    "M104": "set hotend temperature", "M109": "wait for hotend temperature",
    "M140": "set bed temperature", "M190": "wait for bed temperature",
    "M141": "set chamber temperature", "M191": "wait for chamber temperature",
    "M105": "report temperatures", "M106": "fan on", "M107": "fan off",
    "M84": "motors off", "M18": "motors off", "M73": "print progress", "M117": "display message",
    "M400": "wait for moves to finish", "T0": "select the (only) tool",
    "M201": "acceleration limits", "M203": "speed limits", "M204": "acceleration", "M205": "jerk limits",
}
#: The words each command reads; any other word on its line is refused.
WORDS = {
    "G0": "XYZEF", "G1": "XYZEF", "G2": "XYZEFIJR", "G3": "XYZEFIJR", "G4": "PS", "G28": "XYZ",
    "G92": "XYZE", "G17": "", "G20": "", "G21": "", "G90": "", "G91": "", "M82": "", "M83": "",
}
SUPPORTED = ("supported: G0 G1 G2 G3 G4 G17 G20 G21 G28 G90 G91 G92 M82 M83, and (ignored) "
             + " ".join(sorted(IGNORED)))


@dataclass(frozen=True)
class Command:
    """One line's command: `code` (``G1``), `words` (letter -> number as written), `line` (1-based),
    `text` (the line without its comments)."""

    code: str
    words: dict
    line: int
    text: str


def read_gcode(path, *, e_volume: float | None = None, default_speed: float | None = None,
               layer_tolerance: float = LAYER_TOLERANCE, e_volume_key: str = "scene.e_volume") -> Toolpath:
    """Read the G-code file `path` into a `Toolpath`.

    Args:
        e_volume: m3 of material per unit of E as written; needed when the file gives E values.
        default_speed: nozzle speed (m/s) for moves before the first F; without it such a move is refused.
        layer_tolerance: as for `Toolpath` (m).
        e_volume_key: the config key that `e_volume` comes from, for the message when it is missing.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(str(path), str(path), f"a readable G-code text file ({exc.__class__.__name__})") from None
    return parse_gcode(text, str(path), e_volume=e_volume, default_speed=default_speed,
                       layer_tolerance=layer_tolerance, e_volume_key=e_volume_key)


def parse_gcode(text: str, name: str = "<gcode>", *, e_volume: float | None = None,
                default_speed: float | None = None, layer_tolerance: float = LAYER_TOLERANCE,
                e_volume_key: str = "scene.e_volume") -> Toolpath:
    """`read_gcode` on the text of a file called `name` (used in messages)."""
    commands = [c for number, raw in enumerate(text.splitlines(), 1) if (c := parse_line(raw, number, name))]
    has_e = any("E" in c.words for c in commands if c.code in ("G1", "G2", "G3"))
    segments = _Machine(name, has_e, e_volume, default_speed, e_volume_key).run(commands)
    if not segments:
        raise InputError(name, "", "a G-code file with at least one move or dwell")
    return Toolpath(segments, layer_tolerance)


def _strip_comments(raw: str, where: str) -> str:
    """The line without ``;`` comments and ``( ... )`` comments."""
    kept, depth = [], 0
    for char in raw:
        if depth:
            depth = 0 if char == ")" else 1
        elif char == "(":
            depth = 1
        elif char == ";":
            break
        else:
            kept.append(char)
    if depth:
        raise InputError(where, raw.strip(), "a ( comment closed by ) on the same line")
    return "".join(kept)


def parse_line(raw: str, number: int, name: str) -> Command | None:
    """One line's `Command`, None for a blank or comment-only line; refuses what is not understood."""
    where = f"{name}:{number}"
    text = _CHECKSUM.sub("", _strip_comments(raw, where)).strip()
    if not text or text == "%":  # % marks a program's start and end on tape
        return None
    upper = text.upper()
    if re.match(r"(N\d+\s*)?M11[78]\b", upper):  # a message: the rest of the line is free text
        return Command("M117", {}, number, text)
    words, position = [], 0
    while position < len(upper):
        if upper[position].isspace():
            position += 1
            continue
        letter = upper[position]
        if not letter.isalpha():
            raise InputError(where, text, f"words of a letter and a number; cannot read {text[position:]!r}")
        end = position + 1
        while end < len(upper) and not upper[end].isalpha() and not upper[end].isspace():
            end += 1
        written = upper[position + 1:end].strip()
        if written and not _NUMBER.fullmatch(written):
            raise InputError(where, text, f"a number after {letter}; cannot read {written!r}")
        words.append((letter, written))
        position = end
    if words and words[0][0] == "N":  # a line number, as hosts send them
        words = words[1:]
    commands = [(letter, value) for letter, value in words if letter in "GMT"]
    if len(commands) != 1:
        raise InputError(where, text, "one G, M or T command a line")
    letter, value = commands[0]
    if words[0][0] not in "GMT":
        raise InputError(where, text, "the command (G, M or T) first on its line")
    if not value:
        raise InputError(where, text, f"a number after {letter}; cannot read ''")
    if not re.fullmatch(r"\d+(\.0*)?", value):
        raise InputError(where, text, SUPPORTED)
    code = f"{letter}{int(float(value))}"
    if code in IGNORED:
        return Command(code, {}, number, text)
    if code in ("G18", "G19"):
        raise InputError(where, text, "arcs in the XY plane only (G17)")
    if code not in WORDS:
        raise InputError(where, text, SUPPORTED)
    parameters = {}
    for word_letter, word_value in words[1:]:
        if word_letter not in WORDS[code]:
            allowed = " ".join(WORDS[code]) or "no words"
            raise InputError(where, text, f"{code} takes {allowed}; not {word_letter}")
        if word_letter in parameters:
            raise InputError(where, text, f"{word_letter} once a line")
        if not word_value and code != "G28":  # G28 X: an axis named without a value
            raise InputError(where, text, f"a number after {word_letter}; cannot read ''")
        parameters[word_letter] = float(word_value) if word_value else 0.0
    return Command(code, parameters, number, text)


class _Machine:
    """The reader's state: position (m, machine frame), G92 shift, units, modes, E and F."""

    def __init__(self, name, has_e, e_volume, default_speed, e_volume_key):
        self.name, self.has_e = name, has_e
        self.e_volume, self.e_volume_key = e_volume, e_volume_key
        self.speed = default_speed  # m/s; F sets it
        self.here = [0.0, 0.0, 0.0]  # the nozzle starts at the origin (where a slicer's G28 puts it)
        self.shift = [0.0, 0.0, 0.0]  # machine = written * scale + shift (G92)
        self.scale = MM
        self.relative = False  # G91
        self.e_mode = None  # "absolute" (M82), "relative" (M83), None: follows G90/G91
        self.e_position = 0.0
        self.segments = []

    def error(self, command: Command, allowed: str):
        return InputError(f"{self.name}:{command.line}", command.text, allowed)

    def run(self, commands):
        for command in commands:
            self.step(command)
        return self.segments

    def step(self, command: Command):
        code, words = command.code, command.words
        if code in IGNORED:
            return
        if code in ("G20", "G21"):
            self.scale = INCH if code == "G20" else MM
        elif code in ("G90", "G91"):
            self.relative = code == "G91"
        elif code in ("M82", "M83"):
            self.e_mode = "absolute" if code == "M82" else "relative"
        elif code == "G17":
            pass
        elif code == "G92":
            if not words:
                raise self.error(command, "G92 with at least one of X Y Z E")
            for axis, letter in enumerate("XYZ"):
                if letter in words:
                    self.shift[axis] = self.here[axis] - words[letter] * self.scale
            if "E" in words:
                self.e_position = words["E"]
        elif code == "G4":
            seconds = words.get("S", 0.0) + words.get("P", 0.0) / 1000.0  # P in ms, S in s (Marlin)
            if seconds < 0:
                raise self.error(command, "a dwell of P (ms) or S (s) >= 0")
            if seconds > 0:
                self.segments.append(Dwell(self.here, seconds, source=f"{self.name}:{command.line}"))
        elif code == "G28":
            axes = [axis for axis, letter in enumerate("XYZ") if letter in words] or [0, 1, 2]
            target = list(self.here)
            for axis in axes:
                target[axis], self.shift[axis] = 0.0, 0.0
            self._line(command, target, extrudes=False, volume=None)
        else:
            self._move(command)

    def _target(self, words):
        target = list(self.here)
        for axis, letter in enumerate("XYZ"):
            if letter in words:
                value = words[letter] * self.scale
                target[axis] = target[axis] + value if self.relative else value + self.shift[axis]
        return target

    def _flow(self, command: Command):
        """(extrudes, volume) of a G1/G2/G3, and the E position moved on."""
        if not self.has_e:
            return True, None
        if "E" not in command.words:
            return False, None
        e_relative = self.e_mode == "relative" or (self.e_mode is None and self.relative)
        delta = command.words["E"] if e_relative else command.words["E"] - self.e_position
        self.e_position += delta
        if delta <= 0:  # a retraction, or no E: no material laid
            return False, None
        if self.e_volume is None or not self.e_volume > 0:
            raise InputError(self.e_volume_key, self.e_volume,
                             f"a volume per unit of E in m3, > 0: {self.name}:{command.line} gives E values")
        return True, delta * self.e_volume

    def _move(self, command: Command):
        words = command.words
        if "F" in words:
            if not words["F"] > 0:
                raise self.error(command, "F > 0 (units per minute)")
            self.speed = words["F"] * self.scale / 60.0
        target = self._target(words)
        if command.code == "G0":
            if "E" in words:  # G0 never extrudes; its E still moves the E position
                self._flow(command)
            self._line(command, target, extrudes=False, volume=None)
            return
        extrudes, volume = self._flow(command)
        if command.code == "G1":
            self._line(command, target, extrudes, volume)
        else:
            self._arc(command, target, extrudes, volume)

    def _speed(self, command: Command) -> float:
        if self.speed is None:
            raise self.error(command, "a feed rate F (units per minute) before the first move")
        return self.speed

    def _line(self, command, target, extrudes, volume):
        if math.dist(target, self.here) <= POINT_TOLERANCE:
            return  # no motion (a feed rate, a retraction, a prime): no segment
        self.segments.append(Line(self.here, target, self._speed(command), extrudes, volume,
                                  source=f"{self.name}:{command.line}"))
        self.here = target

    def _arc(self, command, target, extrudes, volume):
        words = command.words
        direction = "cw" if command.code == "G2" else "ccw"
        by_radius, by_offset = "R" in words, "I" in words or "J" in words
        if by_radius == by_offset:
            raise self.error(command, f"{command.code} with either I and/or J (centre offsets) or R (radius)")
        if by_radius:
            radius = words["R"] * self.scale
            if radius == 0:
                raise self.error(command, "R other than 0")
            try:
                center = center_from_radius(self.here, target[:2], abs(radius), direction, long_way=radius < 0)
            except ValueError as exc:
                raise self.error(command, f"an arc by R needs {exc}") from None
        else:
            center = (self.here[0] + words.get("I", 0.0) * self.scale, self.here[1] + words.get("J", 0.0) * self.scale)
        try:
            arc = arc_through(self.here, target[:2], target[2], center, direction, self._speed(command), extrudes,
                              volume, source=f"{self.name}:{command.line}")
        except ValueError as exc:
            raise self.error(command, f"an arc needs {exc}") from None
        self.segments.append(arc)
        self.here = target
