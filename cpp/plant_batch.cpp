#include "plant_batch.hpp"

#include <stdexcept>
#include <string>

#include "boundary.hpp"

namespace mobman {

PlantBatch::PlantBatch(const std::vector<const RobotDynamics*>& robots) {
  if (robots.empty()) throw std::invalid_argument("robots: expected at least one robot");
  for (std::size_t i = 0; i < robots.size(); ++i) {
    require(robots[i] != nullptr, ("robots[" + std::to_string(i) + "]").c_str(), "None",
            "a RobotDynamics");
  }
  const RobotDynamics& first = *robots.front();
  nv_ = first.nv();
  state_size_ = first.nq() + first.nv() + 1;  // [q, v, p_ml] (plant.hpp)
  plants_.reserve(robots.size());
  for (std::size_t i = 0; i < robots.size(); ++i) {
    if (robots[i]->nq() != first.nq() || robots[i]->nv() != nv_) {
      throw std::invalid_argument("robots[" + std::to_string(i) + "] has nv = " +
                                  std::to_string(robots[i]->nv()) + ", expected robots[0]'s " +
                                  std::to_string(nv_) + " (one size for the batch)");
    }
    plants_.emplace_back(*robots[i]);
  }
  x_ = VectorXd::Zero(state_size_);
  tau_ = VectorXd::Zero(nv_);
}

void PlantBatch::advance(double* x, const double* tau, const double* tau_d, const bool* active,
                         int substeps, double h) {
  const std::lock_guard<std::mutex> lock(advancing_);
  const std::ptrdiff_t stages = (2 * static_cast<std::ptrdiff_t>(substeps) + 1) * nv_;
  for (int i = 0; i < size(); ++i) {
    if (!active[i]) continue;
    double* row = x + static_cast<std::ptrdiff_t>(i) * state_size_;
    x_ = Eigen::Map<const VectorXd>(row, state_size_);
    tau_ = Eigen::Map<const VectorXd>(tau + static_cast<std::ptrdiff_t>(i) * nv_, nv_);
    try {
      plants_[i].advance(x_, tau_, tau_d + i * stages, substeps, h);
    } catch (const std::domain_error& error) {  // the row's own plant: say which
      throw std::domain_error("plant " + std::to_string(i) + " of the batch: " + error.what());
    }
    Eigen::Map<VectorXd>(row, state_size_) = x_;
  }
}

}  // namespace mobman
