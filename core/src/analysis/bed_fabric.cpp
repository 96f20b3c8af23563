#include "nscd/analysis/bed_fabric.hpp"

#include <vector>

namespace nscd {
namespace {

// Running sum of n n^T over a set of contacts.
struct FabricSum {
  std::int64_t count = 0;
  Mat2 sum = Mat2::Zero();

  void add(const Vec2& normal) {
    ++count;
    sum += normal * normal.transpose();
  }

  ContactFabric result() const {
    ContactFabric fabric;
    fabric.contacts = count;
    if (count > 0) fabric.fabric = principal_values(sum / static_cast<double>(count));
    return fabric;
  }
};

}  // namespace

BedContacts bed_contacts(const Snapshot& snapshot, const TextureSettings& settings) {
  BedContacts report;
  std::vector<int> per_grain(snapshot.grains.size(), 0);
  for (const GrainRecord& grain : snapshot.grains) report.free_grains += grain.fixed ? 0 : 1;
  const std::vector<double> normalised = depth_normalised_forces(snapshot, settings);
  FabricSum all;
  FabricSum strong;
  for (std::size_t k = 0; k < snapshot.contacts.size(); ++k) {
    const ContactRecord& contact = snapshot.contacts[k];
    all.add(contact.normal);
    if (normalised[k] > 1.0) strong.add(contact.normal);
    ++per_grain[static_cast<std::size_t>(contact.a)];
    ++per_grain[static_cast<std::size_t>(contact.b)];
  }
  report.contacts = all.count;
  report.all = all.result();
  report.strong = strong.result();
  std::int64_t ends = 0;
  int rattlers = 0;
  for (std::size_t i = 0; i < snapshot.grains.size(); ++i) {
    if (snapshot.grains[i].fixed) continue;
    ends += per_grain[i];
    rattlers += per_grain[i] < 2 ? 1 : 0;
  }
  if (report.free_grains > 0) {
    report.coordination = static_cast<double>(ends) / report.free_grains;
    report.rattler_fraction = static_cast<double>(rattlers) / report.free_grains;
  }
  return report;
}

}  // namespace nscd
