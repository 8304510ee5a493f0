#include "engine/contact_model.hpp"

#include <cmath>

namespace grainflow {

HertzMindlin::HertzMindlin(const PairMaterial& m)
    : m_(m),
      sqrt_two_e_(std::sqrt(2 * m.effective_youngs_pa)),
      sqrt_eight_g_(std::sqrt(8 * m.effective_shear_pa)),
      damping_prefactor_(-2 * std::sqrt(5.0 / 6.0) * m.beta),
      spring_is_force_(m.tangential == TangentialModel::kMindlinForce ||
                       m.tangential == TangentialModel::kMindlinRescaleForce),
      rescales_(m.tangential == TangentialModel::kMindlinRescale ||
                m.tangential == TangentialModel::kMindlinRescaleForce) {}

}  // namespace grainflow
