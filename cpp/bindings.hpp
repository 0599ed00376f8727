// What the binding files share (cpp/bindings.cpp, cpp/contact_bindings.cpp): the typed arrays
// that cross into the core (float64, C-contiguous, CPU, of fixed rank), their checks against the
// model (cpp/boundary.hpp), and the function that binds each further part into the module.
#pragma once

#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <optional>
#include <string>
#include <vector>

#include "boundary.hpp"
#include "closed_loop.hpp"

namespace mobman {

// Read-only inputs (a float64 copy is made of any other numeric array) and written outputs.
template <std::size_t Rank>
using In = nanobind::ndarray<const double, nanobind::ndim<Rank>, nanobind::c_contig,
                             nanobind::device::cpu>;
template <std::size_t Rank>
using Out = nanobind::ndarray<double, nanobind::ndim<Rank>, nanobind::c_contig,
                              nanobind::device::cpu>;
using IntIn = nanobind::ndarray<const std::int32_t, nanobind::ndim<1>, nanobind::c_contig,
                                nanobind::device::cpu>;
using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

template <class A>
std::vector<std::int64_t> shape_of(const A& a) {
  std::vector<std::int64_t> shape;
  for (std::size_t i = 0; i < a.ndim(); ++i) shape.push_back(static_cast<std::int64_t>(a.shape(i)));
  return shape;
}

template <class A>
void shape(const char* name, const A& a, std::initializer_list<std::int64_t> expected,
           const char* why) {
  require_shape(name, shape_of(a), expected, why);
}

inline Eigen::Map<const Eigen::VectorXd> vec(const In<1>& a) {
  return {a.data(), static_cast<Eigen::Index>(a.shape(0))};
}

inline Eigen::Map<const RowMatrix> mat(const In<2>& a) {
  return {a.data(), static_cast<Eigen::Index>(a.shape(0)), static_cast<Eigen::Index>(a.shape(1))};
}

inline void finite(const char* name, const double* data, std::int64_t size) {
  require(all_finite(data, size), name, "an array with NaN or inf", "finite numbers");
}

inline void finite(const char* name, double value, const char* allowed = "a finite number") {
  require(std::isfinite(value), name, std::to_string(value), allowed);
}

inline void positive(const char* name, double value) {
  require(std::isfinite(value) && value > 0.0, name, std::to_string(value),
          "a finite number > 0");
}

template <class A>
double* data_or_null(const std::optional<A>& a) {
  return a.has_value() ? const_cast<double*>(a->data()) : nullptr;
}

// Rows of a chunk's tables (cpp/closed_loop.hpp) and the Cartesian space's size.
inline constexpr std::int64_t kJointReference = 3;  // p*, p*', p*''
inline constexpr std::int64_t kPathReference = 2;   // h*, h*'
inline constexpr std::int64_t kNoiseRows = 2;       // position, velocity noise
inline constexpr std::int64_t kSpace = 3;           // x, y, z [m]

// A chunk's tables as Python hands them over (_core.ChunkTables): ticks k0 .. k0 + n - 1, the
// arrays kept alive while the core reads them.
struct ChunkTablesIn {
  long k0, n;
  In<3> reference, tau_d;
  std::optional<In<3>> noise;
  ChunkTables view() const {
    return {reference.data(), tau_d.data(), noise.has_value() ? noise->data() : nullptr};
  }
};

// A chunk's outputs as Python hands them over (_core.ChunkOutputs), written in place.
struct ChunkOutputsIn {
  Out<2> q, v, p, p_ref, tau;
  Out<3> diagnostics;
  std::optional<Out<2>> h, h_ref, ee_error;
  ChunkOutputs view() const {
    return {q.data(), v.data(), p.data(), p_ref.data(), tau.data(), diagnostics.data(),
            data_or_null(h), data_or_null(h_ref), data_or_null(ee_error)};
  }
};

// A chunk's settings, tables, outputs and state, checked once against the plant's sizes
// (nq, nv), the controller and the kinematic loop (cpp/chunk_bindings.cpp).
void check_chunk(std::int64_t nq, std::int64_t nv, Controller& controller,
                 KinematicLoop* kinematic_loop, const LoopSettings& settings,
                 const ChunkTablesIn& tables, const ChunkOutputsIn& outputs, const Out<1>& x);

// _core.LoopSettings, ChunkTables, ChunkOutputs and run_chunk (cpp/chunk_bindings.cpp).
void bind_chunk(nanobind::module_& m);

// The contact plant's closed loop, _core.ContactLoop (cpp/contact_bindings.cpp).
void bind_contact_loop(nanobind::module_& m);
// The slip layer around a compiled GPI (cpp/slip_bindings.cpp).
void bind_slip_layer(nanobind::module_& m);

// The compiled realism, _core.Realism, and the status codes (cpp/realism_bindings.cpp).
void bind_realism(nanobind::module_& m);

}  // namespace mobman
