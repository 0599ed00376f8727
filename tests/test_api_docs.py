"""The API reference builds from the docstrings (pdoc), one page per public module, and shows
the names a newcomer looks up first."""

from __future__ import annotations

from conftest import load_script


def test_api_reference_builds_with_a_page_per_public_module(tmp_path):
    script = load_script("make_api_docs")
    pages = script.build(tmp_path)
    names = {page.relative_to(tmp_path).as_posix() for page in pages}
    for module in script.public_modules():
        assert module.replace(".", "/") + ".html" in names, module
    assert not any("/_" in name for name in names)  # private modules stay out
    text = {name: (tmp_path / name).read_text(encoding="utf-8") for name in names}
    for page, name in [("mobman_pin.html", "run_scenario"), ("mobman_pin.html", "simulate"),
                       ("mobman_pin/sim/run.html", "run_scenario"),
                       ("mobman_pin/sim/plant.html", "Mismatch"),
                       ("mobman_pin/sim/options.html", "Integration"),
                       ("mobman_pin/controllers/base.html", "measures_velocity"),
                       ("mobman_pin/results/result.html", "rms_since"),
                       ("mobman_pin/sim/gains_file.html", "load_gains")]:
        assert name in text[page], (page, name)
