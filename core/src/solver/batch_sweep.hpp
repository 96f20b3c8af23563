// The vector update: one sweep over batches of kBatchLanes contacts that share no body, the
// lanes of a batch solved at once with AVX2. It computes every lane with the operations of
// the scalar local solve (gauss_seidel.cpp's solve_one) in the same order, without fused
// multiply-adds, and adds the convergence sums lane by lane in solve order, so a sweep gives
// the bits of the scalar sweep over the same contacts. The scalar sweep is the portable path.
#pragma once

#include <span>

#include "solver/gauss_seidel.hpp"

namespace nscd::detail {

/// True when this build and this processor run the AVX2 update.
bool vector_sweep_available();

/// Copies contacts (a multiple of kBatchLanes, in solve order) into batches, and back.
void pack_batches(std::span<const ContactConstraint> contacts, std::span<ConstraintBatch> batches);
void unpack_impulses(std::span<const ConstraintBatch> batches,
                     std::span<ContactConstraint> contacts);

/// One sweep over `batches` in order, or in the reverse order of contacts when backward; adds
/// to `sums` when it is not null. Only where vector_sweep_available().
void sweep_batches(std::span<ConstraintBatch> batches, std::span<BodyState> states, bool backward,
                   double friction, CheckSums* sums);

}  // namespace nscd::detail
