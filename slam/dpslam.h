#ifndef RFS_SLAM_DPSLAM_H_
#define RFS_SLAM_DPSLAM_H_

#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "core/options.h"
#include "core/progress.h"
#include "core/records.h"
#include "core/rigid.h"
#include "core/status.h"
#include "core/time.h"
#include "slam/occupancy_grid.h"

namespace rfs::slam {

// DP-SLAM: A. Eliazar and R. Parr, "DP-SLAM: Fast, robust simultaneous
// localization and mapping without predetermined landmarks" (IJCAI 2003) and
// "DP-SLAM 2.0" (ICRA 2004); the paper's section III-D runs it on the
// Kinect's horizon scans. A particle filter over robot poses in which the
// particles share ONE occupancy grid through an ancestry tree
// (internal/ancestry_map.h): every cell keeps the observations of the
// ancestry nodes that made them, a particle reads a cell through its
// lineage, and the tree is pruned (dead lineages removed, single-child chains
// merged) every step, so memory follows the map and the particle count
// rather than their product. The map is DP-SLAM 2.0's: each cell holds the
// number of laser stops in it and the laser distance traversed through it;
// a ray crossing length d of a cell with density hits / distance stops there
// with probability 1 - exp(-d * hits / distance), and a beam's likelihood is
// the sum over the cells on its path of (probability the ray stops in that
// cell, having passed all before it) times a Gaussian of the distance
// between that cell and the measured range, normalised by the probability of
// stopping at all along the trace. The defaults are the values of the DP-SLAM
// 0.1.1 release (OpenSLAM; low.c, lowMap.c, laser.h, basic.h, map.h), in
// metres where the code counts grid cells of 1/35 m.

// How odometry increments become proposal samples.
enum class DpSlamMotionModelKind {
  // The odometry motion model of Thrun, Burgard, Fox ("Probabilistic
  // Robotics", 5.4) as the CARMEN importer perturbs reference poses
  // (ingest/importers/odometry_noise.h): the relative motion (dx, dy, dtheta)
  // in the earlier pose's frame, d = hypot(dx, dy), gets Gaussian noise of
  // std alpha1 |dtheta| + alpha2 d on dtheta and alpha3 d + alpha4 |dtheta|
  // on dx and on dy.
  kOdometryNoise,
  // Eliazar and Parr's learned model ("Learning probabilistic motion models
  // for mobile robots", ICML 2004; low.c): the odometry's travelled distance
  // D_o = |(dx, dy)| (signed by the direction of travel) and turn T_o give
  // the true motion along the mean heading (D), across it (C, to the left)
  // and the turn (T), each Gaussian with mean and std linear in D_o and |T_o|
  // (std floored). The base moves D along, C across its mean heading
  // theta + T / 2 and turns by T.
  kLearnedCdt,
};
std::string_view DpSlamMotionModelName(DpSlamMotionModelKind kind);

// One axis of the learned model: mean = mean_per_m * D_o + mean_per_rad *
// T_o; std = max(std_per_m * |D_o| + std_per_rad * |T_o|, min_std). C and D
// are in metres (mean_per_m in m/m, mean_per_rad in m/rad), T in radians.
struct CdtAxis {
  double mean_per_m = 0;
  double mean_per_rad = 0;
  double std_per_m = 0;
  double std_per_rad = 0;
  double min_std = 0;
};

struct DpSlamMotionOptions {
  DpSlamMotionModelKind kind = DpSlamMotionModelKind::kOdometryNoise;
  // kOdometryNoise: the importer's defaults (docs/importers.md). Raising an
  // alpha widens the proposal: more odometry error tolerated, more samples
  // wasted on unlikely poses.
  double alpha1_rad_per_rad = 0.05;
  double alpha2_rad_per_m = 0.02;
  double alpha3_m_per_m = 0.05;
  double alpha4_m_per_rad = 0.01;
  // Floors of the two stds: slip and unmodelled motion that the odometry
  // does not report at all (DP-SLAM floors its stds for the same reason).
  double min_translation_std_m = 0.005;
  double min_rotation_std_rad = 0.002;
  // kLearnedCdt: C (across), D (along), T (turn). Defaults: the ATRV Jr
  // model of AtrvJrMotion().
  CdtAxis c;
  CdtAxis d;
  CdtAxis t;
  // Multiplies every std of either model; 0 turns the proposal into the
  // odometry itself (an odometry-only map with one particle).
  double noise_scale = 1.0;

  // The options a run spec sets, with their ranges (dpslam_options.cc).
  static const OptionSchema<DpSlamMotionOptions>& Schema();
  // InvalidArgument naming the field
  // ("DpSlamMotionOptions.alpha1_rad_per_rad").
  Status Validate() const;
};

// How each particle's samples are drawn at a step.
enum class DpSlamProposal {
  // Through the motion model from the particle's pose (DP-SLAM's own); the
  // samples are weighted by the scan's likelihood.
  kOdometry,
  // The improved proposal of Grisetti, Stachniss, Burgard ("Improved
  // techniques for grid mapping with Rao-Blackwellized particle filters",
  // T-RO 23(1), 2007, section IV): the odometry's prediction is refined by
  // scan matching against the particle's own map (hill climbing on the
  // QuickScore likelihood), K poses x_j around the match are weighted by
  // p(z | x_j, m) p(x_j | x_{t-1}, u), and the particle's samples are drawn
  // from the Gaussian of their weighted mean and covariance; each sample's
  // weight is eta = sum_j p(z | x_j, m) p(x_j | x_{t-1}, u) (times the
  // kernel's cell volume, the Riemann sum of the integral). A particle whose
  // match fails (too far from the prediction, or a flat likelihood) falls
  // back to kOdometry, as Grisetti et al. do.
  kScanMatch,
};
std::string_view DpSlamProposalName(DpSlamProposal proposal);

// When the particles are resampled.
enum class DpSlamResampling {
  // Every step, DP-SLAM's way: particles x samples_per_particle samples,
  // of which at most `particles` distinct ones drawn by weight survive.
  kEveryStep,
  // Only when Kish's effective sample size 1 / sum(w^2) of the particles'
  // weights falls below resample_threshold x particles (Doucet; GMapping,
  // Grisetti et al. 2007 section V): each particle draws one sample per
  // step and carries its weight, multiplied by the sample's likelihood,
  // from step to step; a resampling draws `particles` times (systematic
  // resampling) and the weights start even again. Between resamplings every
  // lineage continues in its own node of the ancestry tree (the merge folds
  // each single-child chain), so the tree still shares everything the
  // lineages have in common. samples_per_particle is not used.
  kAdaptive,
};
std::string_view DpSlamResamplingName(DpSlamResampling resampling);

// The scan matching of the kScanMatch proposal.
struct DpSlamScanMatchOptions {
  // Hill climbing (GMapping's ScanMatcher::optimize): from the odometry's
  // prediction, steps of start_step_m and start_step_rad in each of the six
  // directions while one improves the score, then halved `refinements`
  // times; at most max_evaluations scores. Larger steps escape worse
  // predictions; more refinements give a finer match.
  double start_step_m = 0.05;
  double start_step_rad = 0.05;
  int refinements = 4;
  int max_evaluations = 200;
  // The hill climb scores every match_beam_stride-th of the filter's beams
  // (the kernel and the weight use them all). 2 halves the climb's time,
  // and lost Intel's big loop (mean relative error 0.125 m against 0.046).
  int match_beam_stride = 1;
  // A match further than this from the prediction is taken for a failure.
  double max_correction_m = 0.5;
  double max_correction_rad = 0.35;
  // The kernel: the 3 x 3 x 3 poses at +-kernel_xy_m and +-kernel_theta_rad
  // around the match (GMapping's llsamplerange / lasamplerange: 0.01 m,
  // 0.005 rad); its likelihoods are the full trace's at the match times the
  // QuickScore's ratio at each pose.
  double kernel_xy_m = 0.01;
  double kernel_theta_rad = 0.005;
  // Floors of the proposal's stds: a likelihood far sharper than the kernel
  // would leave a degenerate Gaussian.
  double min_std_m = 0.002;
  double min_std_rad = 0.001;

  static const OptionSchema<DpSlamScanMatchOptions>& Schema();
  Status Validate() const;
};

// DP-SLAM 0.1.1's motion model (low.c) for its iRobot ATRV Jr on carpet, the
// robot of the loop5 log: C mean -0.0107 D_o + 0.0061 T_o, std 0.0630 |D_o| +
// 2.2992 |T_o|; D mean 0.9577 D_o - 0.1731 T_o, std 0.1560 |D_o| + 1.9924
// |T_o|; T mean -0.0003 D_o + 0.9437 T_o, std 0.0008 |D_o| + 0.1405 |T_o|,
// with D_o counted in grid cells of 1/35 m and T_o in radians; floors 0.8
// cells for C and D and 0.1 rad for T. Converted to metres here.
DpSlamMotionOptions AtrvJrMotion();
// The ATRV Jr's laser sits TURN_RADIUS = 0.40 m ahead of its centre of
// rotation (ThisRobot.h): base_T_laser for loop5 with the base at that
// centre.
inline constexpr double kAtrvJrLaserAheadM = 0.40;

struct DpSlamOptions {
  // PARTICLE_NUMBER (50 in the release): the most distinct particles kept
  // per step. More particles keep more pose hypotheses alive through a loop
  // (closing larger loops without a loop-closing step) at a cost roughly
  // linear in the count.
  int particles = 300;
  // SAMPLE_NUMBER = 10 x PARTICLE_NUMBER: proposal samples drawn per step;
  // resampling keeps at most `particles` distinct ones. More samples find
  // the likelihood's peak more finely for a wide proposal.
  int samples_per_particle = 10;
  // Resampling (Localize) draws the next step's samples one by one from the
  // samples' weights; each distinct sample drawn becomes a particle, until
  // `particles` are; the remaining draws go to those particles. The release
  // makes every draw eligible to found a particle (this value equal to
  // samples_per_particle); lowering it lets only the first
  // survivor_draws_per_particle x particles draws do so, which keeps fewer
  // long-shot samples (drawn once, each costing a map update, most dead
  // the next step) at the same number of samples.
  int survivor_draws_per_particle = 10;
  // 1 / MAP_SCALE (35 cells per metre: 2.86 cm). Finer cells sharpen the
  // map and the likelihood and cost time (rays cross more cells) and memory.
  double cell_size_m = 1.0 / 35.0;
  // MAX_SENSE_RANGE (7.95 m): ranges at or beyond it (or the scan's own
  // max_range_m, whichever is smaller) are "no return within reach": the
  // ray is traced this far and clears free space without a stop.
  double max_range_m = 7.95;
  // Returns nearer than this are ignored (the robot's own body).
  double min_range_m = 0.0;
  // Beams this many from either end of every scan are ignored (the Mines
  // logs' Hokuyo sees the robot there: 70 in tinySLAM's test program).
  int margin_beams = 0;
  // Every beam_stride-th beam is used (1: all). DP-SLAM is tuned for the
  // SICK's 180 beams; a 682-beam Hokuyo at stride 3 costs the same.
  int beam_stride = 1;
  // Of those, a beam is used only when its bearing lies at least this far
  // from the last one used (0: every one): the same angular density for
  // scanners of 180 and 360 beams (Intel's 1 degree, Freiburg 079's 0.5).
  // Fewer beams cost proportionally less time and constrain the pose less.
  double min_beam_spacing_rad = 0.0;
  // A scanner that sweeps its beams in bearing order takes this long per
  // radian (the Mines logs' Hokuyo URG-04LX: 0.1 s per turn, 0.1 / (2 pi)
  // s/rad, 67 ms for its 240 degrees): each return is moved into the laser
  // frame of the scan's time stamp (the first beam's) with the odometry's
  // velocity over the last scan interval, as tinySLAM's sweep correction
  // does. 0 (the default): the whole scan is taken at once (a SICK at
  // walking speed; a depth camera's horizon scan).
  double sweep_time_s_per_rad = 0.0;
  // LOW_VARIANCE = 0.017 m^2: the std of the laser's range error as the
  // likelihood models it (0.13 m: much more than the SICK's own, it stands
  // for every unmodelled error: tilt, calibration, surfaces). Lowering it
  // sharpens the likelihood (fewer particles survive each step).
  double range_std_m = std::sqrt(0.017);
  // MAX_TRACE_ERROR = exp(-24 / LOW_VARIANCE in cells^2) = 0.316 at 35
  // cells/m: no beam counts as less likely than this (the base chance that
  // something unmodelled happened), so one bad beam cannot veto a pose.
  double min_beam_likelihood = 0.31586;
  // The full trace of a beam with a return continues this far past the
  // measured range (20 cells in LowLineTrace); Gaussian terms further than
  // this from the range are not evaluated.
  double trace_past_range_m = 20.0 / 35.0;
  // QuickScore: culling passes first score each beam only from this far
  // before to this far past its measured range (3.5 and 3 cells), ignoring
  // what lies nearer.
  double quick_before_m = 3.5 / 35.0;
  double quick_after_m = 3.0 / 35.0;
  // PASSES = 9 and THRESH = 13: both the quick and the full scoring run in
  // `culling_passes` interleaved subsets of the beams; after each, samples
  // more than `culling_log_threshold` below the best log-likelihood are
  // dropped. Lowering the threshold is faster and riskier.
  int culling_passes = 9;
  double culling_log_threshold = 13.0;
  // L_PRIOR: an unobserved cell stops a ray as if it held one stop per 8 m
  // of ray (0.125 per m). L_PRIOR_DIST = 4 cells: a first observation starts
  // from this much ray without a stop, so one hit does not make a cell
  // opaque.
  double prior_stops_per_m = 1.0 / 8.0;
  double prior_distance_m = 4.0 / 35.0;
  // A scan is integrated only once the odometry has moved this far or
  // turned this much since the last integrated scan (LowSlam: 5 cm, 0.03
  // rad); in between, the motion accumulates.
  double min_travel_m = 0.05;
  double min_turn_rad = 0.03;
  // Scans with fewer returns than this (beams used that stopped within
  // range; see sparse_min_returns_on_map for the exception) are not
  // integrated: a narrow depth scan facing open space (the
  // paper's failure case) says nearly nothing about the pose, and trusting
  // it lets the filter collapse onto whatever few beams it has. Their
  // odometry accumulates instead, and the step that ends such a blind
  // stretch of n scans widens its motion noise: the stds' floors (per-step
  // slip the odometry does not see) by sqrt(n + 1), as n + 1 independent
  // steps would add up, and every std by 1 + blind_noise_growth * n (at most
  // max_blind_noise_scale) for odometry that degrades in open space; so the
  // particles cover the blind stretch's drift when walls come back.
  int min_returns = 12;
  // A scan with fewer returns than min_returns is still integrated (with
  // the ordinary motion noise) when at least this many of them land on
  // walls the map already holds (within blind_overlap_radius_m, at the best
  // particle's predicted pose): a few returns on known walls measure the
  // pose, a few on unknown ones only risk it. Near the edge of open space
  // the depth scan sees the last few metres of a corridor's walls, and these
  // scans keep the heading the filter has when the blind stretch begins
  // (the motion input's bearing correction is weakest there). 0: every scan
  // is integrated (as min_returns 0); min_returns or more: no effect.
  int sparse_min_returns_on_map = 6;
  double blind_noise_growth = 0.1;
  double max_blind_noise_scale = 3.0;
  // The widening is only worth its samples when the scan that ends the
  // blind stretch can measure the drift, i.e. sees walls the map held
  // before the stretch: a return counts when it lands (at the best
  // particle's pose moved by the odometry) within blind_overlap_radius_m of
  // a cell that has stopped rays. With fewer than min_overlap_returns such
  // returns (the robot came out of open space facing walls it never saw),
  // the likelihood cannot tell the widened samples apart (it is flat over
  // them: effective sample size near the sample count) and resampling would
  // keep an arbitrary one, a heading error of tens of degrees after a 15 m
  // stretch. The stretch's odometry is then taken as it is, with one
  // ordinary step's floors of noise: its drift stays in the trajectory until
  // the map is seen again, as the odometry's own.
  double blind_overlap_radius_m = 0.3;
  int min_overlap_returns = 12;
  DpSlamMotionOptions motion;
  DpSlamProposal proposal = DpSlamProposal::kOdometry;
  DpSlamScanMatchOptions scan_match;
  DpSlamResampling resampling = DpSlamResampling::kEveryStep;
  // kAdaptive: resample when the effective sample size falls below this
  // share of the particles (GMapping: 0.5). Raising it resamples more often
  // (fewer degenerate particles, faster loss of diversity: a loop closed
  // late may find its right hypothesis gone); 1 resamples every step.
  double resample_threshold = 0.5;
  // Each step's scan likelihood enters the weights raised to this power
  // (GMapping's obsSigmaGain tempers its weights the same way, by far more:
  // 1 / (3 x particles)). Below 1 the weights stay more even: fewer
  // resamplings, and a resampling keeps more of the hypotheses a loop may
  // need; too low, and the weights stop telling right maps from wrong. 1:
  // the likelihood itself.
  double likelihood_exponent = 1.0;
  // The lookup window of the map cache reaches this far beyond the sensor's
  // range around the robot (covering the particles' spread); lookups outside
  // it are correct but slower.
  double window_margin_m = 2.0;
  // Poses or returns further than this from the map origin are refused
  // (ResourceExhausted), against runaway odometry.
  double max_map_extent_m = 5000.0;
  // Where the first pose sits in the run's map frame.
  Rigid2d initial_map_T_base;
  // Seeds every random draw (proposal, resampling): the same scans,
  // odometry, options and seed give the same run, bit for bit on one build.
  uint64_t seed = 1;

  // Every option but the motion model's axes, the start pose and the seed,
  // with their ranges (dpslam_options.cc).
  static const OptionSchema<DpSlamOptions>& Schema();
  // InvalidArgument naming the field ("DpSlamOptions.particles").
  Status Validate() const;
};

// What AddScan did with a scan.
enum class DpSlamStepKind {
  kInitialized,         // The first scan: drawn into the map at the start.
  kIntegrated,          // Weighted, resampled, drawn into the map.
  kSkippedSmallMotion,  // Less motion than min_travel_m / min_turn_rad.
  kSkippedSparse,       // Fewer returns than min_returns, too few on the map.
};
std::string_view DpSlamStepKindName(DpSlamStepKind kind);

// Memory of the shared map and the ancestry tree.
struct DpSlamMemory {
  int64_t ancestry_nodes = 0;
  int64_t map_entries = 0;     // Observation entries in all cells.
  int64_t observed_cells = 0;  // Cells with at least one entry.
  int64_t bytes = 0;           // Capacity of the filter's structures.
};

struct DpSlamStep {
  Time t;
  DpSlamStepKind kind = DpSlamStepKind::kIntegrated;
  // The best particle's base pose after this step (for skipped scans: the
  // last integrated pose moved by the odometry since).
  Rigid2d map_T_base;
  int returns = 0;          // Beams used that stopped within range.
  int beams_used = 0;       // After margins, stride and range limits.
  int samples = 0;          // Proposal samples drawn.
  int quick_survivors = 0;  // After the quick culling passes.
  int survivors = 0;        // After the full scoring.
  int particles = 0;        // Distinct samples kept by resampling.
  // kScanMatch: particles whose samples came from their match, and those
  // that fell back to the motion model.
  int matched = 0;
  int match_failures = 0;
  // Whether this step resampled (always for kEveryStep).
  bool resampled = true;
  // Kish's effective sample size of the samples' normalised weights,
  // 1 / sum(w^2): how many samples carried the posterior this step.
  double effective_particles = 0;
  double noise_scale = 1.0;  // Motion noise multiplier used this step,
  double floor_scale = 1.0;  // and the floors' (after a blind stretch).
  // Sparse scans skipped just before this integrated step, and for such a
  // step its returns landing on walls already mapped (-1: not counted); see
  // DpSlamOptions::min_overlap_returns.
  int blind_scans = 0;
  int overlap_returns = -1;
  double elapsed_ms = 0;  // The whole step.
  double scoring_ms = 0;  // Of which sampling and scoring,
  double update_ms = 0;   // drawing the kept particles into the map,
  double prune_ms = 0;    // and pruning and merging the ancestry.
  DpSlamMemory memory;    // After the step.
};

// The best particle's map as an occupancy grid: each observed cell's
// probability of stopping a ray that crosses it diagonally, 1 - exp(-1.4 *
// cell * hits / distance) (DP-SLAM's PrintMap), cropped to the observed
// cells plus a margin.
struct DpSlamMapOptions {
  double crossing_cells = 1.4;
  int margin_cells = 10;
};

// The online filter. Not thread-safe; movable.
class DpSlam {
 public:
  // base_T_laser places the scanner on the base (loop5: kAtrvJrLaserAheadM
  // ahead; depth horizon scans are in the base frame already: identity).
  // Errors: InvalidArgument for bad options.
  static StatusOr<DpSlam> Create(const DpSlamOptions& options,
                                 const Rigid2d& base_T_laser);
  DpSlam(DpSlam&&) noexcept;
  DpSlam& operator=(DpSlam&&) noexcept;
  ~DpSlam();

  // Integrates one scan given the odometry pose of the base at the scan's
  // time (`odom_T_base` in any odometry frame: only its increments since the
  // last integrated scan are used). Errors: InvalidArgument for a scan
  // without beams, a non-positive or non-finite increment, a time not after
  // the previous scan's, a non-finite odometry pose; ResourceExhausted when
  // the map would exceed max_map_extent_m; Internal for a broken invariant.
  StatusOr<DpSlamStep> AddScan(const Scan2d& scan, const Rigid2d& odom_T_base);

  // The best particle (highest weight at the last integrated step) and its
  // lineage's poses at every scan passed so far: integrated scans from its
  // ancestry, skipped ones by the odometry from the integrated scan before.
  Rigid2d BestPose() const;
  std::vector<OdometryPose> BestTrajectory() const;
  // The best particle's map. Errors: FailedPrecondition before the first
  // scan.
  StatusOr<OccupancyGrid> BestMap(const DpSlamMapOptions& options = {}) const;
  DpSlamMemory Memory() const;
  // The log-likelihood of a scan taken at map_T_base in the best particle's
  // map (the sum over beams of the full-trace scores), for diagnostics and
  // tests. Errors: FailedPrecondition before the first scan.
  StatusOr<double> ScanLogLikelihood(const Scan2d& scan,
                                     const Rigid2d& map_T_base) const;
  int particle_count() const;
  const DpSlamOptions& options() const;

 private:
  struct Impl;
  explicit DpSlam(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// A whole run over a log or survey.
struct DpSlamSummary {
  int particles = 0;  // Options.
  int samples = 0;
  int scans = 0;  // Given.
  int integrated = 0;
  int skipped_small_motion = 0;
  int skipped_sparse = 0;
  int skipped_outside_odometry = 0;  // No odometry at the scan's time.
  double data_s = 0;                 // Time span of the scans used.
  double total_s = 0;                // Wall time of the run.
  double ms_per_integrated_scan = 0;
  double max_ms_per_scan = 0;
  double mean_effective_particles = 0;  // Over integrated steps.
  double min_effective_particles = 0;
  int resamplings = 0;  // Steps that resampled.
  // kScanMatch: the share of particle proposals that fell back to the
  // motion model.
  double match_failure_share = 0;
  DpSlamMemory peak_memory;  // Largest byte count seen after a step.
  DpSlamMemory final_memory;

  // "DP-SLAM: 551 scans (548 integrated, 2 small motion, 0 sparse), 300
  // particles x 10 samples, 41.2 ms per integrated scan (max 97.1),
  // 0.18 s per s of data, effective particles mean 12.3 (min 1.0), peak
  // memory 38.1 MB (412 nodes, 1.2 M entries)".
  std::string ToString() const;
};

struct DpSlamRun {
  // The best particle's map_T_base at every scan with odometry (odom_T_base
  // in OdometryPose's field name; the frame is the run's `map`).
  std::vector<OdometryPose> trajectory;
  std::vector<DpSlamStep> steps;  // One per scan with odometry.
  OccupancyGrid map;
  DpSlamSummary summary;
};

// The options for depth horizon scans with odometry+bearing as the motion
// input (variant `dpslam`; docs/algorithms.md, DP-SLAM): the release's 50
// particles, the depth noise of a Kinect at a few metres (range_std_m
// 0.05), every 4th horizon-scan column, and small rotation noise (alpha1
// 0.05, alpha2 0.01, alpha3 0.03) because that input's heading is already
// corrected.
DpSlamOptions DepthSurveyDpSlamOptions();
// The same for an imported laser log's scans (the variant with scans
// `laser`), chosen by measurement on Freiburg 079 for speed without loss
// of accuracy (docs/algorithms.md, "DP-SLAM's speed"): 5 samples per
// particle and a cull at 8 nats below the best (the release: 10 and 13; a
// sample that far behind after a pass weighs under 3e-4 of the best and is
// almost never drawn), integrated after 0.1 m or 0.05 rad (0.05 m, 0.03
// rad). On the depth survey the same change cost accuracy (ATE 0.191 m
// against 0.145 m), so the depth options keep the release's.
DpSlamOptions LaserLogDpSlamOptions();
// The variant's options with the improved proposal and adaptive resampling
// (docs/algorithms.md: 100 particles, chosen by measurement on the shared
// logs).
DpSlamOptions ScanMatchDpSlamOptions();

// Runs DP-SLAM over a log: the motion input is an odometry pose stream
// (wheel dead reckoning, the online stage's `odometry+bearing`, or a log's
// odometry), interpolated at each scan's time; scans outside its time span
// are skipped and counted. Errors: as DpSlam::Create and AddScan;
// InvalidArgument when no scan lies inside the odometry's time span;
// Cancelled when hooks.cancelled (asked before every scan) returns true.
// Progress is reported after every scan.
StatusOr<DpSlamRun> RunDpSlam(const std::vector<Scan2d>& scans,
                              const std::vector<OdometryPose>& odometry,
                              const Rigid2d& base_T_laser,
                              const DpSlamOptions& options = {},
                              const DpSlamMapOptions& map_options = {},
                              const RunHooks& hooks = {});

}  // namespace rfs::slam

#endif  // RFS_SLAM_DPSLAM_H_
