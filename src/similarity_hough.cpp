// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// Lowe's 4D Hough transform. A bin is (view, x, y, log-scale, orientation); the
// location bin width depends on the scale bin (0.25 x view size x bin scale).
// The votes are collected view by view: each match's 16 (bin, match) pairs, sorted, so
// that a bin's votes are one run, in vote order (and so in match order).
#include "precomp.hpp"
#include "geometry.hpp"
#include "persistence.hpp"

#include <opencv2/core/utils/logger.hpp>

#include <climits>

namespace cv {
namespace {

using namespace recog3d;

//! A bin of one view: location x, y, log-scale s and orientation o indices.
struct BinKey
{
    int x, y, s, o;
    bool operator==(const BinKey& b) const { return x == b.x && y == b.y && s == b.s && o == b.o; }
    bool operator<(const BinKey& b) const
    {
        if (x != b.x)
            return x < b.x;
        if (y != b.y)
            return y < b.y;
        if (s != b.s)
            return s < b.s;
        return o < b.o;
    }
};

// Location bin indices beyond this are garbage input (coordinates near float limits).
const double kMaxBinIndex = 1e6;

//! One vote of a match for a bin.
struct Vote
{
    BinKey key;
    int seq, match;  // seq: the vote's place in vote order
    bool operator<(const Vote& b) const { return key == b.key ? seq < b.seq : key < b.key; }
};

//! What vote() collects for one view, reused across the views of one call.
struct ViewVotes
{
    std::vector<Vote> votes;
    std::vector<std::pair<size_t, size_t> > runs;  // the bins: votes[first, second)
    std::vector<int> queries;
};

//! A bin with enough votes: what orders the clusters, and its matches, keptMatches[begin, begin + size).
struct Kept
{
    int size, view;
    BinKey key;
    int begin;
    bool operator<(const Kept& b) const
    {
        if (size != b.size)
            return size > b.size;
        return view != b.view ? view < b.view : key < b.key;
    }
};

// The parameters, as RECOG3D_PERSISTED_PARAMETERS takes them.
#define RECOG3D_SIMILARITY_HOUGH_PARAMETERS(CHECKED, OWN)                                                    \
    CHECKED(double, OrientationBin, orientationBin_,                                                         \
            value > 0 && value <= 180 && std::abs(360. / value - cvRound(360. / value)) < 1e-9,              \
            "orientationBin must divide 360 degrees")                                                        \
    CHECKED(double, ScaleBin, scaleBin_, value > 1, "scaleBin must be > 1")                                  \
    CHECKED(double, LocationBin, locationBin_, value > 0, "locationBin must be positive")                    \
    CHECKED(int, MinVotes, minVotes_, value >= 1, "minVotes must be at least 1")                             \
    CHECKED(int, MaxBinsPerView, maxBinsPerView_, value >= 1, "maxBinsPerView must be at least 1")

class SimilarityHoughImpl CV_FINAL : public SimilarityHough
{
public:
    SimilarityHoughImpl(double orientationBin, double scaleBin, double locationBin, int minVotes)
    {
        setOrientationBin(orientationBin);
        setScaleBin(scaleBin);
        setLocationBin(locationBin);
        setMinVotes(minVotes);
    }

    void cluster(const std::vector<KeyPoint>& queryKeypoints, const std::vector<DMatch>& matches,
                 const std::vector<std::vector<KeyPoint> >& viewKeypoints, const std::vector<Size>& viewSizes,
                 std::vector<HoughCluster>& clusters) const CV_OVERRIDE
    {
        // `clusters` keeps its elements until the end, so that a caller's vector, reused
        // from call to call, keeps the capacity of their match lists. An exception leaves it empty.
        try
        {
            clusterInto(queryKeypoints, matches, viewKeypoints, viewSizes, clusters);
        }
        catch (...)
        {
            clusters.clear();
            throw;
        }
    }

    RECOG3D_PERSISTED_PARAMETERS(RECOG3D_SIMILARITY_HOUGH_PARAMETERS, 1)

private:
    //! cluster() without its guarantee for `clusters` on exceptions.
    void clusterInto(const std::vector<KeyPoint>& queryKeypoints, const std::vector<DMatch>& matches,
                     const std::vector<std::vector<KeyPoint> >& viewKeypoints, const std::vector<Size>& viewSizes,
                     std::vector<HoughCluster>& clusters) const
    {
        CV_CheckEQ(viewKeypoints.size(), viewSizes.size(), "one size per view is required");
        const int nViews = (int)viewKeypoints.size();
        // The usable matches of each view, in match order; every match is checked.
        std::vector<std::vector<int> > byView(nViews);
        for (size_t i = 0; i < matches.size(); i++)
        {
            const DMatch& m = matches[i];
            if (m.imgIdx < 0 || m.imgIdx >= nViews)
                CV_Error_(Error::StsOutOfRange,
                          ("match %d: imgIdx %d is not a view (%d views)", (int)i, m.imgIdx, nViews));
            checkMatch(m, i, queryKeypoints.size(), viewKeypoints[m.imgIdx].size());
            if (isUsable(queryKeypoints[m.queryIdx]) && isUsable(viewKeypoints[m.imgIdx][m.trainIdx]))
                byView[m.imgIdx].push_back((int)i);
        }
        std::vector<Kept> kept;
        std::vector<int> keptMatches;
        ViewVotes scratch;
        size_t refused = 0;
        for (int v = 0; v < nViews; v++)
            // A bin counts distinct query keypoints, so a view needs minVotes matches for any.
            if ((int)byView[v].size() >= minVotes_)
                refused += vote(v, byView[v], queryKeypoints, viewKeypoints[v], viewSizes[v], matches, scratch,
                                kept, keptMatches);
        if (refused)
            CV_LOG_WARNING(NULL, "recog3d: SimilarityHough: a view reached maxBinsPerView (" << maxBinsPerView_ << "); "
                                 << refused << " votes for new bins were dropped");
        std::sort(kept.begin(), kept.end());
        clusters.resize(kept.size());
        for (size_t k = 0; k < kept.size(); k++)
        {
            HoughCluster& c = clusters[k];
            c.view = kept[k].view;
            c.bin = Vec4i(kept[k].key.x, kept[k].key.y, kept[k].key.s, kept[k].key.o);
            c.matches.assign(keptMatches.begin() + kept[k].begin, keptMatches.begin() + kept[k].begin + kept[k].size);
            c.similarity = binSimilarity(kept[k].key, viewSizes[kept[k].view]);
        }
    }

    /** Votes of view `v` (its usable matches `idx`, ascending) into each match's 16 bins: the
    two nearest of each dimension. Bins are opened in vote order, at most maxBinsPerView;
    returns how many votes for further bins were dropped. A bin with minVotes distinct query
    keypoints is kept; its matches are appended to keptMatches. */
    size_t vote(int v, const std::vector<int>& idx, const std::vector<KeyPoint>& queryKeypoints,
                const std::vector<KeyPoint>& viewKeypoints, Size viewSize, const std::vector<DMatch>& matches,
                ViewVotes& scratch, std::vector<Kept>& kept, std::vector<int>& keptMatches) const
    {
        std::vector<Vote>& votes = scratch.votes;
        std::vector<std::pair<size_t, size_t> >& runs = scratch.runs;
        const int nOrient = cvRound(360. / orientationBin_);
        const double maxDim = std::max(viewSize.width, viewSize.height), logScaleBin = std::log(scaleBin_);
        const Point2d centre((viewSize.width - 1) * 0.5, (viewSize.height - 1) * 0.5);
        votes.clear();
        for (int i : idx)
        {
            const KeyPoint& q = queryKeypoints[matches[i].queryIdx];
            const KeyPoint& t = viewKeypoints[matches[i].trainIdx];
            const double scale = (double)q.size / t.size;
            const double theta = wrapDegrees(keypointAngle(q) - keypointAngle(t));
            // Predicted position of the view image's centre in the query.
            const Matx33d S = similarityMatrix(scale, theta * CV_PI / 180., 0, 0);
            const Point2d d(centre.x - t.pt.x, centre.y - t.pt.y);
            const Point2d p(q.pt.x + S(0, 0) * d.x + S(0, 1) * d.y, q.pt.y + S(1, 0) * d.x + S(1, 1) * d.y);
            // The lower of the two nearest bins in each dimension: floor(v - 0.5).
            const int s = (int)std::floor(std::log(scale) / logScaleBin - 0.5);
            const int o = ((int)std::floor(theta / orientationBin_ - 0.5) + nOrient) % nOrient;  // theta in [-180, 180)
            for (int ds = 0; ds < 2; ds++)
            {
                const double width = locationBin_ * maxDim * std::pow(scaleBin_, s + ds + 0.5);
                const double vx = p.x / width, vy = p.y / width;
                if (!(std::abs(vx) < kMaxBinIndex && std::abs(vy) < kMaxBinIndex))
                    continue;
                const int x = (int)std::floor(vx - 0.5), y = (int)std::floor(vy - 0.5);
                for (int dx = 0; dx < 2; dx++)
                    for (int dy = 0; dy < 2; dy++)
                        for (int dor = 0; dor < 2; dor++)
                            votes.push_back(Vote{ BinKey{ x + dx, y + dy, s + ds, (o + dor) % nOrient },
                                                  (int)votes.size(), i });
            }
        }
        std::sort(votes.begin(), votes.end());
        // The bins, each a run of votes; with more than maxBinsPerView, the ones opened first.
        runs.clear();
        for (size_t a = 0, b; a < votes.size(); a = b)
        {
            for (b = a; b < votes.size() && votes[b].key == votes[a].key; b++) {}
            runs.emplace_back(a, b);
        }
        size_t refused = 0;
        int opened = INT_MAX;  // a bin first voted for before this vote is open
        if (runs.size() > (size_t)maxBinsPerView_)
        {
            std::vector<int> firsts;
            for (const std::pair<size_t, size_t>& r : runs)
                firsts.push_back(votes[r.first].seq);
            std::nth_element(firsts.begin(), firsts.begin() + maxBinsPerView_, firsts.end());
            opened = firsts[maxBinsPerView_];
        }
        std::vector<int>& queries = scratch.queries;
        for (const std::pair<size_t, size_t>& r : runs)
        {
            const size_t a = r.first, b = r.second;
            if (votes[a].seq >= opened)
            {
                refused += b - a;
                continue;
            }
            if ((int)(b - a) < minVotes_)
                continue;
            // A bin counts its distinct query keypoints.
            queries.clear();
            for (size_t k = a; k < b; k++)
                queries.push_back(matches[votes[k].match].queryIdx);
            std::sort(queries.begin(), queries.end());
            if (std::unique(queries.begin(), queries.end()) - queries.begin() < minVotes_)
                continue;
            kept.push_back(Kept{ (int)(b - a), v, votes[a].key, (int)keptMatches.size() });
            for (size_t k = a; k < b; k++)
                keptMatches.push_back(votes[k].match);
        }
        return refused;
    }

    //! The similarity of a bin's centre: query = S * view.
    Matx33d binSimilarity(const BinKey& key, Size viewSize) const
    {
        const double maxDim = std::max(viewSize.width, viewSize.height);
        const double scale = std::pow(scaleBin_, key.s + 0.5), width = locationBin_ * maxDim * scale;
        Matx33d S = similarityMatrix(scale, (key.o + 0.5) * orientationBin_ * CV_PI / 180., 0, 0);
        const Point2d centre((viewSize.width - 1) * 0.5, (viewSize.height - 1) * 0.5);
        S(0, 2) = (key.x + 0.5) * width - (S(0, 0) * centre.x + S(0, 1) * centre.y);
        S(1, 2) = (key.y + 0.5) * width - (S(1, 0) * centre.x + S(1, 1) * centre.y);
        return S;
    }

    double orientationBin_, scaleBin_, locationBin_;
    int minVotes_;
    int maxBinsPerView_ = 200000;
};

} // namespace

Ptr<SimilarityHough> SimilarityHough::create(double orientationBin, double scaleBin, double locationBin, int minVotes)
{
    return makePtr<SimilarityHoughImpl>(orientationBin, scaleBin, locationBin, minVotes);
}

} // namespace cv
