#include "boundary.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace mobman {

std::string shape_text(const std::vector<std::int64_t>& shape) {
  std::string text = "(";
  for (std::size_t i = 0; i < shape.size(); ++i) {
    if (i > 0) text += ", ";
    text += shape[i] == kAnyExtent ? std::string("any") : std::to_string(shape[i]);
  }
  if (shape.size() == 1) text += ",";
  return text + ")";
}

void require_shape(const char* name, const std::vector<std::int64_t>& actual,
                   std::initializer_list<std::int64_t> expected, const char* why) {
  bool ok = actual.size() == expected.size();
  std::size_t i = 0;
  for (const std::int64_t extent : expected) {
    if (!ok) break;
    ok = extent == kAnyExtent || actual[i] == extent;
    ++i;
  }
  if (!ok) {
    throw std::invalid_argument(std::string(name) + " has shape " + shape_text(actual) +
                                ", expected " + shape_text(std::vector<std::int64_t>(expected)) +
                                " (" + why + ")");
  }
}

void require(bool ok, const char* name, const std::string& value, const char* allowed) {
  if (!ok) {
    throw std::invalid_argument(std::string(name) + " = " + value + " is not allowed: expected " +
                                allowed);
  }
}

bool all_finite(const double* data, std::int64_t size) {
  for (std::int64_t i = 0; i < size; ++i) {
    if (!std::isfinite(data[i])) return false;
  }
  return true;
}

std::int64_t checked_product(std::int64_t a, std::int64_t b) {
  if (a < 0 || b < 0) return -1;
  if (a != 0 && b > std::numeric_limits<std::int64_t>::max() / a) return -1;
  return a * b;
}

}  // namespace mobman
