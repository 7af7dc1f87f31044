"""Benchmark of ``granex explore``'s model view: each control's update, in process.

Run: ``.venv/bin/python benchmarks/bench_explore.py [--repeats 3]``

For each control of the model view (the material's and the shaking's), its value is changed
on a :class:`granex.explore.model_page.ModelPage` built on a bokeh Document without a server,
where the callback computes at once: what is timed is the callback's whole work (the model's
numbers and curves, the regime map, the effective VFT fit, and filling the page's sources),
not the browser's drawing or the websocket. Each control alternates between two values (so each
set is a change); the time is the best of the repeats, run round-robin over the controls. The
goal is 1 s per update on this machine (issue 26); the ratio printed is time / 1 s (<= 1 meets
it). Done for each named material (the rate coupling's regime map solves one crossover per
frequency: its slowest).
"""

from __future__ import annotations

import argparse

from _timing import interleaved_best
from bokeh.document import Document

from granex.explore.model_page import ModelPage

GOAL = 1.0  # s per update (issue 26)

#: control -> two values to alternate (display units, as typed in the page)
CHANGES: dict[str, tuple[str, str]] = {
    "a_s": ("1000", "640"), "f_s": ("60", "113"), "gamma": ("0.2", "0.05"),
    "a0": ("25", "18.769"), "theta_el": ("0.06", "0.05"), "theta_f": ("0.8", "0.76"),
    "n": ("5", "3"), "parent": ("laplace", "gaussian"),
    "coupling": ("walk", "fixed"), "attempt": ("fixed time", "cycle"),
}


def _setter(page: ModelPage, key: str, values: tuple[str, str]):
    def run() -> None:  # whichever of the two values is a change
        widget = page.controls[key]
        widget.value = values[1] if widget.value == values[0] else values[0]
        assert "error" not in page.status.text, page.status.text

    return run


def _slider(page: ModelPage):
    def run() -> None:  # the browser sets value, then value_throttled on release
        slider = page.controls["a_slider"]
        value = 2.9 if slider.value == 2.5 else 2.5
        slider.value = value
        slider.trigger("value_throttled", None, value)

    return run


def _preset(page: ModelPage, names: tuple[str, str]):
    state = {"i": 0}  # the page shows names[0]: the first call sets names[1]

    def run() -> None:
        state["i"] ^= 1
        page.controls["preset"].value = names[state["i"]]

    return run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    print(f"granex explore, model view: one control's update (callback), best of "
          f"{args.repeats}; goal {GOAL:g} s")
    worst = 0.0
    for preset in ("paper_material", "default_material", "rate_material"):
        page = ModelPage(Document())
        page.controls["preset"].value = preset
        page.controls["attempt_time"].value = "1"  # used when "attempt" is "fixed time"
        if preset == "rate_material":
            page.controls["n"].value = "3"  # used when "coupling" is "fixed"
            page.controls["coupling"].value = "rate"
        fns = {key: _setter(page, key, values) for key, values in CHANGES.items()
               if not (preset == "rate_material" and key in ("n", "attempt"))}
        if preset == "rate_material":
            fns["coupling"] = _setter(page, "coupling", ("fixed", "rate"))
            fns["rate"] = _setter(page, "rate", ("2000", "3287.71"))
        fns["a_slider"] = _slider(page)
        wall, cpu = interleaved_best(list(fns.values()), args.repeats)
        print(f"\n{preset}:")
        print(f"  {'control':<12} {'wall [s]':>9} {'cpu [s]':>8} {'ratio to goal':>14}")
        for key, w, c in zip(fns, wall, cpu, strict=True):
            print(f"  {key:<12} {w:9.3f} {c:8.3f} {w / GOAL:14.2f}")
            worst = max(worst, w)
        other = "default_material" if preset != "default_material" else "paper_material"
        (w,), (c,) = interleaved_best([_preset(page, (preset, other))], args.repeats)
        print(f"  {'preset':<12} {w:9.3f} {c:8.3f} {w / GOAL:14.2f}")
        worst = max(worst, w)
    print(f"\nslowest update: {worst:.3f} s, ratio to the {GOAL:g} s goal {worst / GOAL:.2f} "
          f"({'meets' if worst <= GOAL else 'misses'} it)")


if __name__ == "__main__":
    main()
