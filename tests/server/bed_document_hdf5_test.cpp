// The HDF5 variant of the bed document (storage/bed_document_hdf5.hpp): a bed written with its
// velocities reads back as the JSON document of the same bed, to the same id.
#include "storage/bed_document_hdf5.hpp"

#include <gtest/gtest.h>

#include <filesystem>

#include "nscd/api/bed_document.hpp"
#include "support/bed_documents.hpp"
#include "temporary_folder.hpp"

namespace nscd {
namespace {

TEST(BedDocumentHdf5, ABedWithItsVelocitiesReadsBackAsItsDocument) {
  testing::TemporaryFolder folder;
  nlohmann::json document = test_support::little_bed();
  const std::size_t n = document["grain_radius"].size();
  for (std::size_t i = 0; i < n; ++i) {
    document["grain_velocity"].push_back({0.5 - 0.1 * static_cast<double>(i), 0.25});
    document["grain_angular_velocity"].push_back(-0.125 * static_cast<double>(i));
  }
  const Result<api::ImportedBed> bed = api::parse_bed_document(document);
  ASSERT_TRUE(bed.ok()) << bed.status().to_string();
  for (const bool moving : {true, false}) {
    api::ImportedBed written = bed.value();
    if (!moving) {
      for (DiskDef& disk : written.bed.disks) {
        disk.velocity = Vec2(0.0, 0.0);
        disk.angular_velocity = 0.0;
      }
    }
    const std::filesystem::path file = folder.path() / (moving ? "moving.h5" : "resting.h5");
    ASSERT_TRUE(storage::write_bed_hdf5(file, written.bed, written.width));
    const Result<nlohmann::json> read = storage::read_bed_hdf5(file);
    ASSERT_TRUE(read.ok()) << read.status().to_string();
    EXPECT_EQ(read.value().contains("grain_velocity"), moving);
    const Result<api::ImportedBed> again = api::parse_bed_document(read.value());
    ASSERT_TRUE(again.ok()) << again.status().to_string();
    EXPECT_EQ(again.value().id, api::bed_id(written.bed, written.width)) << moving;
    EXPECT_EQ(api::bed_to_json(again.value().bed, again.value().width),
              api::bed_to_json(written.bed, written.width));
  }
}

}  // namespace
}  // namespace nscd
