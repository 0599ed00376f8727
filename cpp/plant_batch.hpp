// N reduced plants stepped in one call (the vector environment, issue 17 item 4; mirrors N
// mobman_pin/sim/compiled.py Plant objects): each its own robot (parameters, a drawn mismatch)
// and its own disturbance table, each advanced by Plant::advance (eq 18 by RK4), so a batch
// gives N single plants' states bit for bit. A batch holds one scratch state for all its rows:
// advance() runs one call at a time (a mutex), so that threads stepping one batch each get the
// serial result.
#pragma once

#include <mutex>
#include <vector>

#include "plant.hpp"

namespace mobman {

class PlantBatch {
 public:
  // One plant per robot; every robot of the first one's sizes (nq, nv), none null (a None
  // crossing from Python).
  explicit PlantBatch(const std::vector<const RobotDynamics*>& robots);

  int size() const { return static_cast<int>(plants_.size()); }
  int nv() const { return nv_; }
  int state_size() const { return state_size_; }

  // Advance row i of x (size() rows of state_size(), row-major) by `substeps` RK4 steps of h
  // under row i of tau (size() rows of nv) held, with rows i of tau_d (size() blocks of
  // 2 substeps + 1 stage rows of nv, as Plant::advance reads them), for every i with active[i];
  // the other rows are left as they are. Concurrent calls run one after the other.
  void advance(double* x, const double* tau, const double* tau_d, const bool* active,
               int substeps, double h);

 private:
  std::vector<Plant> plants_;
  int nv_, state_size_;
  VectorXd x_, tau_;  // one row, reused
  std::mutex advancing_;  // guards x_, tau_ and the plants' scratch
};

}  // namespace mobman
