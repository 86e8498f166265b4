// The whole detection, top to bottom (paper §4): threshold → connected components → CCCs →
// five-point target → planar pose. One object per vision thread; everything is allocated at
// construction, detect() allocates nothing. Per-stage timings are recorded on every call.
#pragma once

#include <array>
#include <span>
#include <vector>

#include "teleaid/geometry/camera_model.hpp"
#include "teleaid/geometry/homography.hpp"
#include "teleaid/geometry/target_model.hpp"
#include "teleaid/geometry/transform.hpp"
#include "teleaid/image/image.hpp"
#include "teleaid/vision/blurred_ccc.hpp"
#include "teleaid/vision/card_outline.hpp"
#include "teleaid/vision/ccc.hpp"
#include "teleaid/vision/connected_components.hpp"
#include "teleaid/vision/detector_params.hpp"
#include "teleaid/vision/planar_pose.hpp"
#include "teleaid/vision/ring_model_fit.hpp"
#include "teleaid/vision/stage_times.hpp"
#include "teleaid/vision/target.hpp"
#include "teleaid/vision/threshold.hpp"
#include "teleaid/vision/windowed_search.hpp"

namespace teleaid {

struct Detection {
    bool found = false;
    const char* reason = "";                                 // why not found (a static string), empty when found
    std::array<Eigen::Vector2d, kTargetPoints> points_px{};  // model order, distorted image
    std::array<Ccc, kTargetPoints> cccs{};                   // the five CCCs, model order
    PlanarPose pose;                                         // T_camera_target and its quality
    int ccc_count = 0;                                       // CCCs seen in the whole image
    bool completed = false;    // the fifth CCC was found by a window search from the other four
    bool symmetric = false;    // from rings measured by point symmetry (smeared or blurred)
    bool out_of_time = false;  // not found because the frame's time budget ran out
    StageTimes times;
};

// What the caller knows of the target from the frames before (the tracker, just after losing it).
struct DetectHint {
    // The rings were about this large (outer radius, px) a moment ago: a target can not shrink
    // to the small-target path's few pixels within a few frames, so that search is skipped.
    double recent_ring_radius_px = 0.0;  // 0: not known
};

class Detector {
public:
    static constexpr int kMaxWindowPx = 320;               // largest window searched for one CCC
    static constexpr std::size_t kMaxCompletionCccs = 12;  // above this, no four-point completion
    static constexpr std::size_t kEarlySolveCccs = 10;  // the symmetry path solves after each new CCC up to this many
    static constexpr int kMaxCompletionSearches = 16;   // window searches per frame at most

    Detector(const CameraModel& camera, const TargetModel& target, const DetectorParams& params);

    // Full-image search (the ACQUIRE state). The image must have the camera's size. The result
    // is owned by the detector and valid until the next call.
    const Detection& detect(ImageView image, const DetectHint& hint = {});

    // Operator contrast controls and other live changes.
    void set_threshold_params(const ThresholdParams& p) {
        threshold_.set_params(p);
        params_.threshold = p;
    }
    const DetectorParams& params() const { return params_; }
    const CameraModel& camera() const { return camera_; }
    const TargetModel& target() const { return target_; }
    // The CCCs of the last detect(), for debugging and drawing.
    std::span<const Ccc> last_cccs() const { return last_cccs_; }

    // Matches CCCs to the model and estimates the pose; shared with the tracker's windowed search.
    // A match is refused where another of `cccs` or `others` (another path's measurements of
    // the same image) lies on the card between or beside its rings: a grid of rings holds the
    // target's layout many times over, and the target's card is blank there.
    bool solve(std::span<const Ccc> cccs, Detection& out, std::span<const Ccc> others = {});
    bool card_is_clear(std::span<const Ccc> cccs, std::span<const Ccc> five, const Transform& T_camera_target) const;

private:
    // Four CCCs that fit the model with one missing predict where the fifth is; a window
    // search there, thresholded at the four's own grey levels, often finds it.
    bool complete_from_four(ImageView image, std::span<const Ccc> cccs, Detection& out);
    // The rings smeared by motion or blurred past the CCC gates: dark components measured by
    // point symmetry; five with one streak and the target's layout make a detection.
    bool detect_symmetric(ImageView image, Detection& out);
    // Small, faint rings that no threshold separates: local maxima of a box difference-of-means
    // (darker inside than around) at ring scales, as guesses for the point-symmetry measurement.
    void blob_candidates(ImageView image);
    // The first `n_blobs` of ring_blobs_ (up to `max_layouts` of their layouts), too small to be measured one by one: five in the
    // target's layout (loosely, at the blobs' rough centres) give a pose, and the five rings
    // fitted together from it (TargetRingsFitter) must show their holes; true on a detection.
    bool fit_small_target(ImageView image, std::size_t n_blobs, int max_layouts, const Deadline& deadline,
                          Detection& out);
    // The joint fit of the five rings (TargetRingsFitter) from a pose guess and both of its
    // planar minima, then solve()'s checks; true on a detection.
    bool fit_small_from(ImageView image, const PlanarPose& guess, Detection& out);
    // The same from the white card's outline (find_card_quads): a far target's card is a bright
    // quadrilateral where its rings are too faint to rank among the blobs.
    bool fit_small_on_cards(ImageView image, const Deadline& deadline, Detection& out);
    // Ranks the blobs by their correlation with a blurred ring of their scale (ring_blobs_).
    void rank_ring_blobs(ImageView image);
    // The best normalised correlation with ring template t within `reach` px of centre_px, and where.
    double best_ring_correlation(ImageView image, std::size_t t, Eigen::Vector2d centre_px, int reach,
                                 Eigen::Vector2d& best_at) const;
    // symmetric_order_: the dark components of a ring's size that may be smeared rings, largest first.
    void order_smeared_components(ImageView image);
    // A candidate the symmetry measurement refused on its own streak estimate.
    struct SymmetryRetry {
        BlurredRingGuess guess;
        double radius = 0.0;
        std::uint32_t component = UINT32_MAX;
    };
    // The target's rings share one streak: the refused candidates are measured again with the
    // found rings' median streak (a smeared card corner lengthens a ring's own), and join
    // symmetric_cccs_.
    void retry_with_common_streak(ImageView image, const BlurredRingLimits& limits, std::span<SymmetryRetry> retries);

    CameraModel camera_;
    TargetModel target_;
    DetectorParams params_;
    AdaptiveThreshold threshold_;
    ConnectedComponents components_;
    CccExtractor cccs_;
    std::span<const Ccc> last_cccs_;
    std::array<TargetMatch, 8> matches_{};
    WindowedSearch window_;
    BlurredRingMeter symmetry_;
    TargetRingsFitter rings_fit_;
    std::vector<Ccc> blob_cccs_;  // ring_blobs_ as rough CCCs, for the layout search
    std::vector<Ccc> symmetric_cccs_;
    std::vector<std::pair<double, std::uint32_t>> symmetric_order_;
    struct BlobCandidate {
        double score;
        Eigen::Vector2d centre_px;
        double radius_px;
        double hole_score = 0.0;  // the hole's lightness against the band, in the same units
    };
    static void keep_strongest_per_place(std::vector<BlobCandidate>& blobs);
    std::vector<BlobCandidate> blobs_;       // by box-filter response, for the symmetry measurement
    std::vector<BlobCandidate> ring_blobs_;  // by correlation with a blurred ring, for the ring model
    CardOutlineScratch card_scratch_;
    CardPoseScratch card_pose_scratch_;
    DetectHint hint_;  // this detect()'s
    // The small-target path's rings are at most kRadii.back() px; one seen at more than this
    // many times that a few frames ago is not among them.
    static constexpr double kRecentlyLargerThanSmall = 1.5;
    std::array<CardQuad, 4> cards_{};  // the largest card-shaped bright components
    // Ring scales (outer radius px) below what the threshold's components find reliably, and a
    // blurred ring's image at each for ranking the blobs.
    static constexpr std::array<double, 3> kRadii{3.0, 4.2, 6.0};
    static constexpr std::size_t kMaxRankedBlobs = 512;
    static constexpr std::size_t kMaxLayoutBlobs = 36;  // the best-correlated blobs searched for the layout
    static constexpr std::size_t kSmallLayoutsRanked = 64;
    static constexpr double kSmallTargetShare = 0.3;  // of the frame's budget, for the small target first
    // A small target's two poses are told apart where their fits differ by this many σ² of
    // cost; poses closer than kSamePoseDeg are one.
    static constexpr double kPoseEvidenceSigma2 = 9.0;
    static constexpr double kSamePoseDeg = 2.0;
    static constexpr double kMaxSmallRotationSigmaDeg = 1.6;  // the best-ranked, for the small target's layout search
    static constexpr double kMinRingCorrelation = 0.3;
    static constexpr int kCardRingReachPx = 3;  // a ring is looked for this far from where its card puts it
    std::array<std::vector<float>, 3> ring_templates_;
    std::array<int, 3> template_half_{};
    std::array<double, 3> template_mean_{}, template_var_{};
    std::vector<std::uint32_t> integral_;  // (width + 1) × (height + 1)
    Deadline deadline_;                    // this frame's (CccParams::time_budget_ms)
    Detection result_;
};

}  // namespace teleaid
