#!/usr/bin/env bash
# The compiled core under AddressSanitizer and UndefinedBehaviorSanitizer (issue 19): builds
# mobman_pin._core with -fsanitize=address,undefined (CMake option MOBMAN_SANITIZE) in a build
# folder of its own, then runs the boundary fuzz and the engine-equivalence tests with that core
# in place of the installed one. Any finding (a read outside an array, a use after free,
# undefined behaviour) stops the run with a report and a non-zero exit.
#
#   scripts/sanitizer_check.sh [pytest arguments]   # default: the tests below
#
# Not part of .ci/run: the sanitized build alone takes a few minutes on two cores (README,
# "Security"). Needs the build requirements in the environment (pyproject.toml, build-system).
set -euo pipefail
cd "$(dirname "$0")/.."
build=build/sanitize
python=${PYTHON:-python3}

cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DMOBMAN_SANITIZE=ON \
      -DPython_EXECUTABLE="$(command -v "$python")" >/dev/null
cmake --build "$build"
core=$(ls "$build"/_core*.so)

# Python itself is not instrumented: the sanitizer runtime is preloaded, and a sitecustomize
# puts the sanitized core in sys.modules before mobman_pin imports its own.
boot=$(mktemp -d)
trap 'rm -rf "$boot"' EXIT
cat >"$boot/sitecustomize.py" <<PY
import importlib.machinery, importlib.util, sys
_loader = importlib.machinery.ExtensionFileLoader("mobman_pin._core", "$PWD/$core")
_spec = importlib.util.spec_from_loader("mobman_pin._core", _loader)
_module = importlib.util.module_from_spec(_spec)
_loader.exec_module(_module)
sys.modules["mobman_pin._core"] = _module
PY

if [ "$#" -eq 0 ]; then
    set -- tests/test_core_boundary.py \
        "tests/test_engines.py::test_scenarios_agree" \
        "tests/test_engines.py::test_saturation_agrees" \
        "tests/test_engines.py::test_pieces_agree_with_their_python_twins" \
        "tests/test_engines.py::test_plant_step_agrees_with_rk4_in_numpy" \
        "tests/test_engines.py::test_state_written_back" \
        "tests/test_engines.py::test_divergence_is_the_same_error" \
        "tests/test_contact_loop.py" \
        "tests/test_realism_compiled.py" \
        "tests/test_compiled_model_api.py" \
        "tests/test_vector_env.py::test_the_batched_plant_is_n_single_plants" \
        "tests/test_vector_env.py::test_the_batch_boundary_refuses_on_both_sides" \
        tests/test_plant_batch_boundary.py \
        "tests/test_samplers.py::test_bezier_sampler_equals_its_python_twin" \
        "tests/test_samplers.py::test_disturbance_sampler_equals_its_python_twin" \
        "tests/test_samplers.py::test_path_sampler_equals_its_python_twin" \
        "tests/test_samplers.py::test_the_core_refuses_a_bad_description" \
        "tests/test_samplers.py::test_the_core_refuses_a_table_of_another_shape_or_bad_times" \
        "tests/test_samplers.py::test_fuzz_bezier_sampler_is_a_clean_error_or_a_valid_description" \
        "tests/test_samplers.py::test_fuzz_disturbance_sampler_is_a_clean_error_or_a_valid_description"
fi
# libstdc++ too: Python does not link it, and ASan's __cxa_throw interceptor needs the real one
# loaded first (else any C++ exception, e.g. Pinocchio's Python iterators, aborts the run)
export LD_PRELOAD="$(c++ -print-file-name=libasan.so) $(c++ -print-file-name=libstdc++.so)"
# Python's own allocations are never freed at exit: leak reports would be noise
export ASAN_OPTIONS=detect_leaks=0:abort_on_error=1:halt_on_error=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
export PYTHONPATH="$boot${PYTHONPATH:+:$PYTHONPATH}"
"$python" -c "import mobman_pin._core as core, sys; assert '$build' in core.__file__, core.__file__"
# -s: a sanitizer's report goes to standard error as the process aborts, which pytest's capture
# would swallow; -n 0: one process, so the report is this one's
"$python" -m pytest -q -s -n 0 -p no:cacheprovider "$@"
echo "sanitizer check: clean (AddressSanitizer, UndefinedBehaviorSanitizer; $core)"
