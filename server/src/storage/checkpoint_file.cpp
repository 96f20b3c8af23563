#include "storage/checkpoint_file.hpp"

#include <unistd.h>

#include <bit>
#include <cstdio>
#include <set>

#include <hdf5.h>

#include <cstddef>
#include <cstdio>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "storage/hdf5_io.hpp"
#include "storage/partial_files.hpp"

namespace nscd::storage {

using hdf5::Id;
using hdf5::read_attribute;
using hdf5::read_doubles;
using hdf5::read_ints;
using hdf5::Writer;

namespace {

constexpr const char* kFormat = "granular-texture checkpoint";

std::vector<double> flatten(const std::vector<Vec2>& points) {
  std::vector<double> values;
  values.reserve(2 * points.size());
  for (const Vec2& p : points) values.insert(values.end(), {p.x(), p.y()});
  return values;
}

std::vector<Vec2> pairs_of(const std::vector<double>& values) {
  std::vector<Vec2> points;
  points.reserve(values.size() / 2);
  for (std::size_t i = 0; i + 1 < values.size(); i += 2) {
    points.emplace_back(values[i], values[i + 1]);
  }
  return points;
}

void write_world(Writer& w, hid_t parent, const WorldState& state) {
  Id group = w.group(parent, "world");
  const hid_t g = group.get();
  w.attribute(g, "step_count", state.step_count);
  w.attribute(g, "gravity_x", state.gravity.x());
  w.attribute(g, "gravity_y", state.gravity.y());
  w.attribute(g, "friction", state.friction);
  w.attribute(g, "solver_tolerance", state.solver_tolerance);
  w.attribute(g, "steps_since_rebuild", std::int64_t{state.steps_since_rebuild});
  w.attribute(g, "candidates_stale", std::int64_t{state.candidates_stale});
  w.attribute(g, "strip_count", std::int64_t{state.strip_count});
  w.attribute(g, "solver_random_state", state.solver_random_state);

  std::vector<Vec2> position, velocity;
  std::vector<double> radius, spin;
  std::vector<std::int64_t> fixed;
  for (const DiskDef& d : state.disks) {
    position.push_back(d.position);
    velocity.push_back(d.velocity);
    radius.push_back(d.radius);
    spin.push_back(d.angular_velocity);
    fixed.push_back(d.fixed ? 1 : 0);
  }
  w.doubles(g, "position", flatten(position), 2);
  w.doubles(g, "velocity", flatten(velocity), 2);
  w.doubles(g, "radius", radius);
  w.doubles(g, "angular_velocity", spin);
  w.ints(g, "fixed", fixed);
  w.doubles(g, "predicted", flatten(state.predicted), 2);
  w.doubles(g, "angle", state.angle);
  w.doubles(g, "positions_at_rebuild", flatten(state.positions_at_rebuild), 2);
  w.ints(g, "strip_of_body",
         std::vector<std::int64_t>(state.strip_of_body.begin(), state.strip_of_body.end()));

  std::vector<Vec2> wall_point, wall_normal;
  for (const WallDef& wall : state.walls) {
    wall_point.push_back(wall.point);
    wall_normal.push_back(wall.normal);
  }
  w.doubles(g, "wall_point", flatten(wall_point), 2);
  w.doubles(g, "wall_normal", flatten(wall_normal), 2);

  std::vector<std::int64_t> pair;  // a, other, wall
  std::vector<double> impulse;     // r_n, r_t
  for (const WorldState::Candidate& c : state.candidates) {
    pair.insert(pair.end(), {c.a, c.other, c.wall ? 1 : 0});
    impulse.insert(impulse.end(), {c.rn, c.rt});
  }
  w.ints(g, "candidate_pair", pair, 3);
  w.doubles(g, "candidate_impulse", impulse, 2);
}

Result<WorldState> read_world(hid_t parent) {
  Id group(H5Gopen2(parent, "world", H5P_DEFAULT), H5Gclose);
  if (!group.ok()) return Status::failure("checkpoint", "it has no world group");
  const hid_t g = group.get();
  WorldState state;
  double gravity_x = 0.0, gravity_y = 0.0;
  std::int64_t steps_since_rebuild = 0, stale = 0, strip_count = 0;
  std::vector<double> position, velocity, radius, spin, predicted, rebuild, wall_point, wall_normal,
      impulse;
  std::vector<std::int64_t> fixed, strips, pair;
  const bool ok =
      read_attribute(g, "step_count", state.step_count) &&
      read_attribute(g, "gravity_x", gravity_x) && read_attribute(g, "gravity_y", gravity_y) &&
      read_attribute(g, "friction", state.friction) &&
      read_attribute(g, "solver_tolerance", state.solver_tolerance) &&
      read_attribute(g, "steps_since_rebuild", steps_since_rebuild) &&
      read_attribute(g, "candidates_stale", stale) &&
      read_attribute(g, "strip_count", strip_count) &&
      read_attribute(g, "solver_random_state", state.solver_random_state) &&
      read_doubles(g, "position", position) && read_doubles(g, "velocity", velocity) &&
      read_doubles(g, "radius", radius) && read_doubles(g, "angular_velocity", spin) &&
      read_ints(g, "fixed", fixed) && read_doubles(g, "predicted", predicted) &&
      read_doubles(g, "angle", state.angle) && read_doubles(g, "positions_at_rebuild", rebuild) &&
      read_ints(g, "strip_of_body", strips) && read_doubles(g, "wall_point", wall_point) &&
      read_doubles(g, "wall_normal", wall_normal) && read_ints(g, "candidate_pair", pair) &&
      read_doubles(g, "candidate_impulse", impulse);
  const std::size_t n = radius.size();
  if (!ok || position.size() != 2 * n || velocity.size() != 2 * n || spin.size() != n ||
      fixed.size() != n || wall_point.size() != wall_normal.size() || pair.size() % 3 != 0 ||
      impulse.size() != 2 * (pair.size() / 3) || strip_count < 1 || strip_count > 64) {
    return Status::failure("checkpoint", "its world group is damaged");
  }
  state.gravity = Vec2(gravity_x, gravity_y);
  state.steps_since_rebuild = static_cast<std::int32_t>(steps_since_rebuild);
  state.candidates_stale = stale != 0;
  state.strip_count = static_cast<std::int32_t>(strip_count);
  for (std::size_t i = 0; i < n; ++i) {
    state.disks.push_back({Vec2(position[2 * i], position[2 * i + 1]), radius[i],
                           Vec2(velocity[2 * i], velocity[2 * i + 1]), spin[i], fixed[i] != 0});
  }
  state.predicted = pairs_of(predicted);
  state.positions_at_rebuild = pairs_of(rebuild);
  state.strip_of_body.assign(strips.begin(), strips.end());
  const std::vector<Vec2> points = pairs_of(wall_point);
  const std::vector<Vec2> normals = pairs_of(wall_normal);
  for (std::size_t k = 0; k < points.size(); ++k) state.walls.push_back({points[k], normals[k]});
  for (std::size_t c = 0; c < pair.size() / 3; ++c) {
    state.candidates.push_back({static_cast<std::int32_t>(pair[3 * c]),
                                static_cast<std::int32_t>(pair[3 * c + 1]), pair[3 * c + 2] != 0,
                                impulse[2 * c], impulse[2 * c + 1]});
  }
  // World::restore checks that the arrays agree and every index is in range.
  return state;
}

void write_onset(Writer& w, hid_t parent, const OnsetState& onset) {
  Id group = w.group(parent, "onset");
  const hid_t g = group.get();
  w.attribute(g, "in_episode", std::int64_t{onset.in_episode});
  w.attribute(g, "episode_theta_start", onset.episode.theta_start);
  w.attribute(g, "episode_theta_end", onset.episode.theta_end);
  w.attribute(g, "episode_theta_peak", onset.episode.theta_peak);
  w.attribute(g, "episode_peak_energy", onset.episode.peak_energy);
  w.attribute(g, "episode_step", onset.episode_step);
  w.attribute(g, "flowing_since", onset.flowing_since);
  w.attribute(g, "confirmed", std::int64_t{onset.confirmed});
  w.attribute(g, "confirmed_step", onset.confirmed_step);
  std::vector<double> precursors;
  for (const Precursor& p : onset.precursors) {
    precursors.insert(precursors.end(), {p.theta_start, p.theta_end, p.theta_peak, p.peak_energy});
  }
  w.doubles(g, "precursors", precursors, 4);
}

Result<OnsetState> read_onset(hid_t parent) {
  Id group(H5Gopen2(parent, "onset", H5P_DEFAULT), H5Gclose);
  if (!group.ok()) return Status::failure("checkpoint", "it has no onset group");
  const hid_t g = group.get();
  OnsetState onset;
  std::int64_t in_episode = 0, confirmed = 0;
  std::vector<double> precursors;
  const bool ok = read_attribute(g, "in_episode", in_episode) &&
                  read_attribute(g, "episode_theta_start", onset.episode.theta_start) &&
                  read_attribute(g, "episode_theta_end", onset.episode.theta_end) &&
                  read_attribute(g, "episode_theta_peak", onset.episode.theta_peak) &&
                  read_attribute(g, "episode_peak_energy", onset.episode.peak_energy) &&
                  read_attribute(g, "episode_step", onset.episode_step) &&
                  read_attribute(g, "flowing_since", onset.flowing_since) &&
                  read_attribute(g, "confirmed", confirmed) &&
                  read_attribute(g, "confirmed_step", onset.confirmed_step) &&
                  read_doubles(g, "precursors", precursors);
  if (!ok || precursors.size() % 4 != 0) {
    return Status::failure("checkpoint", "its onset group is damaged");
  }
  onset.in_episode = in_episode != 0;
  onset.confirmed = confirmed != 0;
  for (std::size_t k = 0; k < precursors.size(); k += 4) {
    onset.precursors.push_back(
        {precursors[k], precursors[k + 1], precursors[k + 2], precursors[k + 3]});
  }
  return onset;
}

// A list of velocity profiles: time, theta, energy and slab count per profile (P x 4), and
// their v_x one after the other.
void write_profiles(Writer& w, hid_t parent, const char* name,
                    const std::vector<VelocityProfile>& profiles) {
  Id group = w.group(parent, name);
  std::vector<double> heads, vx;
  for (const VelocityProfile& p : profiles) {
    heads.insert(heads.end(), {p.time, p.theta, p.energy, static_cast<double>(p.vx.size())});
    vx.insert(vx.end(), p.vx.begin(), p.vx.end());
  }
  w.doubles(group.get(), "heads", heads, 4);
  w.doubles(group.get(), "vx", vx);
}

bool read_profiles(hid_t parent, const char* name, std::vector<VelocityProfile>& profiles) {
  Id group(H5Gopen2(parent, name, H5P_DEFAULT), H5Gclose);
  std::vector<double> heads, vx;
  if (!group.ok() || !read_doubles(group.get(), "heads", heads) ||
      !read_doubles(group.get(), "vx", vx) || heads.size() % 4 != 0) {
    return false;
  }
  std::size_t used = 0;
  for (std::size_t k = 0; k < heads.size(); k += 4) {
    const double count = heads[k + 3];
    if (!(count >= 0.0) || used + static_cast<std::size_t>(count) > vx.size()) return false;
    const auto begin = vx.begin() + static_cast<std::ptrdiff_t>(used);
    used += static_cast<std::size_t>(count);
    profiles.push_back(
        {heads[k], heads[k + 1], heads[k + 2],
         std::vector<double>(begin, vx.begin() + static_cast<std::ptrdiff_t>(used))});
  }
  return used == vx.size();
}

// The single numbers of an Avalanche in one row (steps and counts are exact in a double).
constexpr std::size_t kAvalancheNumbers = 16;

std::vector<double> avalanche_numbers(const Avalanche& a) {
  return {a.theta_start,
          a.theta_stop,
          static_cast<double>(a.start_step),
          static_cast<double>(a.stop_step),
          a.duration,
          a.peak_energy,
          a.theta_peak,
          a.peak_time,
          a.energy_released,
          static_cast<double>(a.mobilised),
          a.flowing_depth,
          a.height_before,
          a.height_after,
          a.rest_theta,
          a.arrested ? 1.0 : 0.0,
          static_cast<double>(a.aftershocks)};
}

Avalanche avalanche_from(const double* n) {
  Avalanche a;
  a.theta_start = n[0];
  a.theta_stop = n[1];
  a.start_step = static_cast<std::int64_t>(n[2]);
  a.stop_step = static_cast<std::int64_t>(n[3]);
  a.duration = n[4];
  a.peak_energy = n[5];
  a.theta_peak = n[6];
  a.peak_time = n[7];
  a.energy_released = n[8];
  a.mobilised = static_cast<int>(n[9]);
  a.flowing_depth = n[10];
  a.height_before = n[11];
  a.height_after = n[12];
  a.rest_theta = n[13];
  a.arrested = n[14] != 0.0;
  a.aftershocks = static_cast<int>(n[15]);
  return a;
}

void write_cycle(Writer& w, hid_t file, const CycleState& cycle) {
  Id group = w.group(file, "cycle");
  const hid_t g = group.get();
  w.attribute(g, "phase", std::int64_t{static_cast<std::uint8_t>(cycle.phase)});
  w.attribute(g, "phase_step", cycle.phase_step);
  w.attribute(g, "phase_theta", cycle.phase_theta);
  write_onset(w, g, cycle.rise_onset);
  std::vector<double> ended;
  for (std::size_t k = 0; k < cycle.avalanches.size(); ++k) {
    const Avalanche& a = cycle.avalanches[k];
    const std::vector<double> row = avalanche_numbers(a);
    ended.insert(ended.end(), row.begin(), row.end());
    const std::string prefix = "avalanche_" + std::to_string(k);
    write_profiles(w, g, (prefix + "_peak").c_str(), {a.peak_profile});
    write_profiles(w, g, (prefix + "_profiles").c_str(), a.profiles);
  }
  w.doubles(g, "avalanches", ended, kAvalancheNumbers);
  if (!cycle.track) return;
  const AvalancheTrack& t = *cycle.track;
  Id track_group = w.group(g, "track");
  const hid_t tg = track_group.get();
  w.attribute(tg, "start_step", t.start_step);
  w.attribute(tg, "theta_start", t.theta_start);
  w.attribute(tg, "height_before", t.height_before);
  w.attribute(tg, "work", t.work);
  w.attribute(tg, "peak_energy", t.peak_energy);
  w.attribute(tg, "theta_peak", t.theta_peak);
  w.attribute(tg, "peak_step", t.peak_step);
  w.attribute(tg, "end_step", t.end_step);
  w.attribute(tg, "end_theta", t.end_theta);
  w.attribute(tg, "moving", std::int64_t{t.moving});
  w.attribute(tg, "stopped", std::int64_t{t.stopped});
  w.attribute(tg, "aftershocks", std::int64_t{t.aftershocks});
  w.attribute(tg, "calm_steps", t.calm_steps);
  w.doubles(tg, "displacement", flatten(t.displacement), 2);
  w.doubles(tg, "last_position", flatten(t.last_position), 2);
  write_profiles(w, tg, "peak_profile", {t.peak_profile});
  write_profiles(w, tg, "profiles", t.profiles);
}

Result<CycleState> read_cycle(hid_t file) {
  const auto damaged = [] { return Status::failure("checkpoint", "its cycle group is damaged"); };
  Id group(H5Gopen2(file, "cycle", H5P_DEFAULT), H5Gclose);
  if (!group.ok()) return damaged();
  const hid_t g = group.get();
  CycleState cycle;
  std::int64_t phase = 0;
  std::vector<double> ended;
  if (!read_attribute(g, "phase", phase) || !read_attribute(g, "phase_step", cycle.phase_step) ||
      !read_attribute(g, "phase_theta", cycle.phase_theta) ||
      !read_doubles(g, "avalanches", ended) || ended.size() % kAvalancheNumbers != 0 || phase < 0 ||
      phase > static_cast<std::int64_t>(CyclePhase::rise)) {
    return damaged();
  }
  cycle.phase = static_cast<CyclePhase>(phase);
  Result<OnsetState> onset = read_onset(g);
  if (!onset.ok()) return onset.status();
  cycle.rise_onset = std::move(onset).value();
  for (std::size_t k = 0; k < ended.size() / kAvalancheNumbers; ++k) {
    Avalanche a = avalanche_from(&ended[k * kAvalancheNumbers]);
    const std::string prefix = "avalanche_" + std::to_string(k);
    std::vector<VelocityProfile> peak;
    if (!read_profiles(g, (prefix + "_peak").c_str(), peak) || peak.size() != 1 ||
        !read_profiles(g, (prefix + "_profiles").c_str(), a.profiles)) {
      return damaged();
    }
    a.peak_profile = std::move(peak.front());
    cycle.avalanches.push_back(std::move(a));
  }
  if (H5Lexists(g, "track", H5P_DEFAULT) <= 0) return cycle;
  Id track_group(H5Gopen2(g, "track", H5P_DEFAULT), H5Gclose);
  const hid_t tg = track_group.get();
  AvalancheTrack t;
  std::int64_t moving = 0, stopped = 0, aftershocks = 0;
  std::vector<double> displacement, last_position;
  std::vector<VelocityProfile> peak;
  const bool ok =
      track_group.ok() && read_attribute(tg, "start_step", t.start_step) &&
      read_attribute(tg, "theta_start", t.theta_start) &&
      read_attribute(tg, "height_before", t.height_before) && read_attribute(tg, "work", t.work) &&
      read_attribute(tg, "peak_energy", t.peak_energy) &&
      read_attribute(tg, "theta_peak", t.theta_peak) &&
      read_attribute(tg, "peak_step", t.peak_step) && read_attribute(tg, "end_step", t.end_step) &&
      read_attribute(tg, "end_theta", t.end_theta) && read_attribute(tg, "moving", moving) &&
      read_attribute(tg, "stopped", stopped) && read_attribute(tg, "aftershocks", aftershocks) &&
      read_attribute(tg, "calm_steps", t.calm_steps) &&
      read_doubles(tg, "displacement", displacement) &&
      read_doubles(tg, "last_position", last_position) && read_profiles(tg, "peak_profile", peak) &&
      peak.size() == 1 && read_profiles(tg, "profiles", t.profiles) &&
      displacement.size() == last_position.size() && displacement.size() % 2 == 0;
  if (!ok) return damaged();
  t.moving = moving != 0;
  t.stopped = stopped != 0;
  t.aftershocks = static_cast<int>(aftershocks);
  t.displacement = pairs_of(displacement);
  t.last_position = pairs_of(last_position);
  t.peak_profile = std::move(peak.front());
  cycle.track = std::move(t);
  return cycle;
}

// A digest of a snapshot's content, to tell two snapshots of one step apart (an episode run
// again takes its snapshots anew): 64-bit words mixed FNV-style, field by field (the records'
// padding is not read).
std::uint64_t snapshot_digest(const Snapshot& snapshot) {
  std::uint64_t hash = 0xcbf29ce484222325ull;
  const auto mix = [&hash](std::uint64_t word) {
    hash ^= word;
    hash *= 0x100000001b3ull;
    hash ^= hash >> 29;
  };
  const auto mix_double = [&mix](double value) { mix(std::bit_cast<std::uint64_t>(value)); };
  mix(static_cast<std::uint64_t>(snapshot.step));
  mix_double(snapshot.theta_degrees);
  mix_double(snapshot.width);
  mix_double(snapshot.friction);
  mix(snapshot.grains.size());
  for (const GrainRecord& g : snapshot.grains) {
    mix_double(g.position.x());
    mix_double(g.position.y());
    mix_double(g.radius);
    mix(g.fixed ? 1 : 0);
    mix_double(g.velocity.x());
    mix_double(g.velocity.y());
    mix_double(g.angular_velocity);
  }
  mix(snapshot.contacts.size());
  for (const ContactRecord& c : snapshot.contacts) {
    mix((static_cast<std::uint64_t>(static_cast<std::uint32_t>(c.a)) << 32) |
        static_cast<std::uint32_t>(c.b));
    mix_double(c.point.x());
    mix_double(c.point.y());
    mix_double(c.normal.x());
    mix_double(c.normal.y());
    mix_double(c.normal_force);
    mix_double(c.tangential_force);
  }
  return hash;
}

// The file of a snapshot in the checkpoint's folder.
std::string snapshot_file_name(std::int64_t step, std::uint64_t digest) {
  char name[64];
  std::snprintf(name, sizeof name, "%012lld-%016llx.h5", static_cast<long long>(step),
                static_cast<unsigned long long>(digest));
  return name;
}

// A counter added after the format's first version: 0 in a checkpoint written before it.
bool read_count(hid_t object, const char* name, std::int64_t& out) {
  if (H5Aexists(object, name) <= 0) {
    out = 0;
    return true;
  }
  return read_attribute(object, name, out);
}

void write_tilt(Writer& w, hid_t file, const TiltCheckpoint& tilt) {
  w.attribute(file, "step", tilt.step);
  w.attribute(file, "relax_steps", tilt.relax_steps);
  w.attribute(file, "unconverged_steps", tilt.unconverged_steps);
  w.attribute(file, "fallback_steps", tilt.fallback_steps);
  w.attribute(file, "episodes_rerun", std::int64_t{tilt.episodes_rerun});
  w.attribute(file, "max_penetration", tilt.max_penetration);
  w.attribute(file, "was_in_episode", std::int64_t{tilt.was_in_episode});
  w.attribute(file, "rerunning", std::int64_t{tilt.rerunning});
  w.attribute(file, "relax_seconds", tilt.relax_seconds);
  w.attribute(file, "tilt_seconds", tilt.tilt_seconds);
  const BedReport& bed = tilt.bed;
  w.attribute(file, "bed_free_grains", std::int64_t{bed.free_grains});
  w.attribute(file, "bed_base_grains", std::int64_t{bed.base_grains});
  w.attribute(file, "bed_height", bed.height);
  w.attribute(file, "bed_solid_fraction", bed.solid_fraction);
  w.attribute(file, "bed_settle_steps", bed.settle_steps);
  w.attribute(file, "bed_settled", std::int64_t{bed.settled});
  w.attribute(file, "bed_final_energy", bed.final_energy);
  write_world(w, file, tilt.world);
  write_onset(w, file, tilt.onset);
  hdf5::write_series(w, file, tilt.series);
  // The snapshots are files of their own (write_checkpoint_file): here, their keys.
  std::vector<std::uint64_t> keys;
  for (const std::shared_ptr<const Snapshot>& snapshot : tilt.snapshots) {
    keys.push_back(static_cast<std::uint64_t>(snapshot->step));
    keys.push_back(snapshot_digest(*snapshot));
  }
  w.dataset(file, "snapshot_keys", H5T_NATIVE_UINT64, keys.data(), keys.size() / 2, 2);
  if (tilt.episode_start) {
    const TiltCheckpoint::EpisodeStart& episode = *tilt.episode_start;
    Id group = w.group(file, "episode_start");
    w.attribute(group.get(), "step", episode.step);
    w.attribute(group.get(), "series_size", episode.series_size);
    w.attribute(group.get(), "snapshot_count", episode.snapshot_count);
    w.attribute(group.get(), "unconverged_steps", episode.unconverged_steps);
    w.attribute(group.get(), "max_penetration", episode.max_penetration);
    w.attribute(group.get(), "fallback_steps", episode.fallback_steps);
    write_world(w, group.get(), episode.world);
    write_onset(w, group.get(), episode.onset);
  }
  if (tilt.cycle) write_cycle(w, file, *tilt.cycle);
}

Status read_tilt(hid_t file, TiltCheckpoint& tilt, const std::filesystem::path& snapshots_dir) {
  std::int64_t episodes_rerun = 0, was_in_episode = 0, rerunning = 0;
  std::int64_t free_grains = 0, base_grains = 0, settled = 0;
  BedReport& bed = tilt.bed;
  const bool ok = read_attribute(file, "step", tilt.step) &&
                  read_attribute(file, "relax_steps", tilt.relax_steps) &&
                  read_attribute(file, "unconverged_steps", tilt.unconverged_steps) &&
                  read_attribute(file, "episodes_rerun", episodes_rerun) &&
                  read_attribute(file, "max_penetration", tilt.max_penetration) &&
                  read_attribute(file, "was_in_episode", was_in_episode) &&
                  read_attribute(file, "rerunning", rerunning) &&
                  read_attribute(file, "relax_seconds", tilt.relax_seconds) &&
                  read_attribute(file, "tilt_seconds", tilt.tilt_seconds) &&
                  read_attribute(file, "bed_free_grains", free_grains) &&
                  read_attribute(file, "bed_base_grains", base_grains) &&
                  read_attribute(file, "bed_height", bed.height) &&
                  read_attribute(file, "bed_solid_fraction", bed.solid_fraction) &&
                  read_attribute(file, "bed_settle_steps", bed.settle_steps) &&
                  read_attribute(file, "bed_settled", settled) &&
                  read_attribute(file, "bed_final_energy", bed.final_energy);
  if (!ok || !read_count(file, "fallback_steps", tilt.fallback_steps)) {
    return Status::failure("checkpoint", "its attributes are damaged");
  }
  tilt.episodes_rerun = static_cast<int>(episodes_rerun);
  tilt.was_in_episode = was_in_episode != 0;
  tilt.rerunning = rerunning != 0;
  bed.free_grains = static_cast<int>(free_grains);
  bed.base_grains = static_cast<int>(base_grains);
  bed.settled = settled != 0;

  Result<WorldState> world = read_world(file);
  if (!world.ok()) return world.status();
  tilt.world = std::move(world).value();
  Result<OnsetState> onset = read_onset(file);
  if (!onset.ok()) return onset.status();
  tilt.onset = std::move(onset).value();
  Id series(H5Gopen2(file, "series", H5P_DEFAULT), H5Gclose);
  if (!series.ok()) return Status::failure("checkpoint", "it has no series");
  Result<std::vector<SeriesPoint>> points = hdf5::read_series_group(series.get());
  if (!points.ok()) return Status::failure("checkpoint", "its series is damaged");
  tilt.series = std::move(points).value();

  std::vector<std::uint64_t> keys;
  std::vector<hsize_t> dims;
  if (!hdf5::read_values(file, "snapshot_keys", H5T_NATIVE_UINT64, keys, dims) ||
      (!keys.empty() && (dims.size() != 2 || dims[1] != 2))) {
    return Status::failure("checkpoint", "it has no snapshot keys");
  }
  for (std::size_t k = 0; k + 1 < keys.size(); k += 2) {
    const auto step = static_cast<std::int64_t>(keys[k]);
    const std::filesystem::path path = snapshots_dir / snapshot_file_name(step, keys[k + 1]);
    Id one(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
    if (!one.ok()) {
      return Status::failure("checkpoint",
                             "its snapshot " + path.filename().string() + " is missing or damaged");
    }
    Result<Snapshot> snapshot =
        hdf5::read_snapshot_group(one.get(), hdf5::snapshot_group_name(step));
    if (!snapshot.ok() || snapshot_digest(snapshot.value()) != keys[k + 1]) {
      return Status::failure("checkpoint",
                             "its snapshot " + path.filename().string() + " is damaged");
    }
    tilt.snapshots.push_back(std::make_shared<const Snapshot>(std::move(snapshot).value()));
  }

  if (H5Lexists(file, "episode_start", H5P_DEFAULT) > 0) {
    Id group(H5Gopen2(file, "episode_start", H5P_DEFAULT), H5Gclose);
    TiltCheckpoint::EpisodeStart episode;
    const bool episode_ok =
        group.ok() && read_attribute(group.get(), "step", episode.step) &&
        read_attribute(group.get(), "series_size", episode.series_size) &&
        read_attribute(group.get(), "snapshot_count", episode.snapshot_count) &&
        read_attribute(group.get(), "unconverged_steps", episode.unconverged_steps) &&
        read_attribute(group.get(), "max_penetration", episode.max_penetration) &&
        read_count(group.get(), "fallback_steps", episode.fallback_steps);
    if (!episode_ok) return Status::failure("checkpoint", "its episode start is damaged");
    Result<WorldState> episode_world = read_world(group.get());
    if (!episode_world.ok()) return episode_world.status();
    episode.world = std::move(episode_world).value();
    Result<OnsetState> episode_onset = read_onset(group.get());
    if (!episode_onset.ok()) return episode_onset.status();
    episode.onset = std::move(episode_onset).value();
    tilt.episode_start = std::move(episode);
  }
  if (H5Lexists(file, "cycle", H5P_DEFAULT) > 0) {
    Result<CycleState> cycle = read_cycle(file);
    if (!cycle.ok()) return cycle.status();
    tilt.cycle = std::move(cycle).value();
  }
  return {};
}

}  // namespace

Status write_checkpoint_file(const std::filesystem::path& path, const CheckpointContent& content) {
  // The snapshots first, each written once into a file of its own (a snapshot never changes
  // once taken): a checkpoint writes only those taken since the last one.
  const std::filesystem::path dir = checkpoint_snapshots_dir(path);
  std::error_code error;
  std::filesystem::create_directories(dir, error);
  if (error) {
    return Status::failure("checkpoint", "cannot create " + dir.string() + ": " + error.message());
  }
  std::set<std::string> kept;
  for (const std::shared_ptr<const Snapshot>& snapshot : content.tilt.snapshots) {
    const std::string name = snapshot_file_name(snapshot->step, snapshot_digest(*snapshot));
    kept.insert(name);
    if (std::filesystem::exists(dir / name, error)) continue;
    Status written = hdf5::write_atomically(
        dir / name, "checkpoint snapshot",
        [&](Writer& w, hid_t file) { hdf5::write_snapshot(w, file, *snapshot); });
    if (!written.ok()) return written;
  }
  Status written = hdf5::write_atomically(path, "checkpoint", [&](Writer& w, hid_t file) {
    w.attribute(file, "format", std::string(kFormat));
    w.attribute(file, "format_version", std::int64_t{kCheckpointFormatVersion});
    w.attribute(file, "params_json", content.params_json);
    w.attribute(file, "program_version", content.program_version);
    w.attribute(file, "outcome_json", content.outcome_json);
    write_tilt(w, file, content.tilt);
  });
  if (!written.ok()) return written;
  // Only now that the new checkpoint is in place: the snapshots it no longer holds (the window
  // moved on, an episode was run again) and the partial files of killed writers.
  for (const auto& entry : std::filesystem::directory_iterator(dir, error)) {
    const std::string name = entry.path().filename().string();
    const bool ours_partial = name.ends_with(".partial") && writer_of(name) == ::getpid();
    if (!kept.contains(name) && !ours_partial) std::filesystem::remove(entry.path(), error);
  }
  return written;
}

std::uintmax_t remove_checkpoint(const std::filesystem::path& checkpoint) {
  const std::uintmax_t bytes = checkpoint_bytes(checkpoint);
  std::error_code error;
  std::filesystem::remove(checkpoint, error);
  std::filesystem::remove_all(checkpoint_snapshots_dir(checkpoint), error);
  return bytes;
}

std::uintmax_t checkpoint_bytes(const std::filesystem::path& checkpoint) {
  std::error_code error;
  std::uintmax_t bytes = std::filesystem::file_size(checkpoint, error);
  if (error) bytes = 0;
  for (const auto& entry :
       std::filesystem::directory_iterator(checkpoint_snapshots_dir(checkpoint), error)) {
    const std::uintmax_t one = entry.file_size(error);
    if (!error) bytes += one;
  }
  return bytes;
}

Result<CheckpointContent> read_checkpoint_file(const std::filesystem::path& path) {
  const hdf5::LibraryLock library;
  Id file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!file.ok()) {
    return Status::failure(
        "checkpoint", path.filename().string() + " cannot be opened as an HDF5 file (truncated?)");
  }
  const hid_t f = file.get();
  std::string format;
  std::int64_t version = 0;
  if (!hdf5::read_text(f, "format", false, format) || format != kFormat) {
    return Status::failure("checkpoint",
                           path.filename().string() + " is not a checkpoint of this program");
  }
  if (!read_attribute(f, "format_version", version) || version != kCheckpointFormatVersion) {
    return Status::failure("checkpoint", path.filename().string() + " has format version " +
                                             std::to_string(version) + "; this program reads " +
                                             std::to_string(kCheckpointFormatVersion));
  }
  CheckpointContent content;
  if (!hdf5::read_text(f, "params_json", false, content.params_json) ||
      !hdf5::read_text(f, "program_version", false, content.program_version) ||
      !hdf5::read_text(f, "outcome_json", false, content.outcome_json)) {
    return Status::failure("checkpoint", path.filename().string() + " is damaged");
  }
  Status status = read_tilt(f, content.tilt, checkpoint_snapshots_dir(path));
  if (!status.ok()) {
    return Status::failure("checkpoint",
                           path.filename().string() + ": " + status.errors().front().message);
  }
  return content;
}

}  // namespace nscd::storage
