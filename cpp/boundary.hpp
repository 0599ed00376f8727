// The checks at the Python boundary of the core: every array that crosses into C++
// has the shape the model gives it (nq = 3 + n, nv = 2 + n, n arm joints, 2 substeps + 1 RK4
// stages, chunk length n), every index is inside the table it indexes, before any pointer is
// read. A failed check throws std::invalid_argument, which nanobind raises as ValueError, with
// one line naming the argument, its shape and the shape the model needs.
//
// mobman_pin/sim/compiled.py checks the same things first, with the package's ParameterError;
// these checks are the second line, for a caller of mobman_pin._core itself: whatever reaches
// the core, it never reads or writes outside an array.
#pragma once

#include <cstdint>
#include <initializer_list>
#include <string>
#include <vector>

namespace mobman {

// The expected extent of one axis of an array; kAnyExtent accepts every length.
constexpr std::int64_t kAnyExtent = -1;

// "(a, b, c)" for a shape.
std::string shape_text(const std::vector<std::int64_t>& shape);

// Throws std::invalid_argument "<name> has shape <actual>, expected <expected> (<why>)" unless
// actual matches expected (kAnyExtent matching any length).
void require_shape(const char* name, const std::vector<std::int64_t>& actual,
                   std::initializer_list<std::int64_t> expected, const char* why);

// Throws std::invalid_argument "<name> = <value> is not allowed: expected <allowed>" unless ok.
void require(bool ok, const char* name, const std::string& value, const char* allowed);

// Every entry finite (no NaN, no inf): the robot description's numbers.
bool all_finite(const double* data, std::int64_t size);

// a * b, or -1 when it overflows int64 (sizes of tables computed from user integers).
std::int64_t checked_product(std::int64_t a, std::int64_t b);

}  // namespace mobman
