// The generic peer of the roof stage: OpenCV's point-pair-feature detector (contrib's
// ppf_match_3d, Drost et al. 2010) fitting each true component's template in the crop a run would
// give a detection boxing it — the location a perfect detector gives, so its figures bound what
// the generic method finds unaided (its matcher pairs every scene point with every other: a whole
// building's cloud is out of its reach). Its most voted pose is kept: OpenCV 4.6's ICP left these
// crops' poses further off than the vote did.
#pragma once
#include <filesystem>
#include <memory>

#include "library/catalogue.hpp"

namespace jishou {

struct PpfPeerSettings {
  double crop_margin_fraction = 0.2;  // the scene: the true component's box grown by this × its largest extent …
  double crop_margin_m = 0.05;        // … plus this (m): the crop a run gives a detection boxing it
  double model_sampling = 0.07;      // PPF: model sampling step, relative to the model's diameter
  double distance_step = 0.05;       // PPF: distance quantisation, relative to the diameter
  double scene_sample_step = 1.0 / 5;  // PPF: every this-th scene point votes as a reference
  double scene_distance = 0.05;      // PPF: scene subsampling, relative to the diameter
  std::size_t template_points = 2000;  // the template sampled with normals for training
  int normal_neighbours = 10;        // the scene's normals from this many neighbours
  double near_m = 0.1;               // a pose whose template box centre lies this near the truth's is near it (m)
};

struct PpfPeerResult {
  int truth = 0;           // true components
  int within_lod300 = 0;   // fitted within LoD 300 by the truth scorer (same template, RMS ≤ 0.02 m)
  int near = 0;            // the fit's box centre within near_m of the truth's (any heading)
  double seconds = 0;      // training (templates new to the peer), normals and matching
};

// The peer over buildings: each template trained once, at unit scale (OpenCV's training takes
// seconds); a building's scene is brought to it by the building's true size grade (the peer fits
// rigidly). Single-threaded, deterministic for its inputs.
class PpfPeer {
 public:
  explicit PpfPeer(const Library& lib, PpfPeerSettings st = {});
  ~PpfPeer();
  // One synthetic building (DIR/scan.ply, DIR/truth.json).
  PpfPeerResult building(const std::filesystem::path& dir);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace jishou
