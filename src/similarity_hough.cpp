// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// Lowe's 4D Hough transform. A bin is (view, x, y, log-scale, orientation); the
// location bin width depends on the scale bin (0.25 x view size x bin scale),
// so a match computes its location bins once per scale bin it votes into.
// Bins live in a per-thread open-addressing table keyed by the 5-tuple.
#include "precomp.hpp"
#include "geometry.hpp"
#include "persistence.hpp"

#include <opencv2/core/utils/logger.hpp>

namespace cv {
namespace {

using namespace recog3d;

struct BinKey
{
    int view, x, y, s, o;
    bool operator==(const BinKey& b) const { return view == b.view && x == b.x && y == b.y && s == b.s && o == b.o; }
    bool operator<(const BinKey& b) const
    {
        if (view != b.view)
            return view < b.view;
        if (x != b.x)
            return x < b.x;
        if (y != b.y)
            return y < b.y;
        if (s != b.s)
            return s < b.s;
        return o < b.o;
    }
};

//! Multiply-xor hash of the five fields; the high bits are folded in for the table's mask.
struct BinKeyHash
{
    size_t operator()(const BinKey& k) const
    {
        uint64_t h = (uint64_t)(uint32_t)k.view * 0x9E3779B97F4A7C15ull ^
                     (uint64_t)(uint32_t)k.x * 0xBF58476D1CE4E5B9ull ^ (uint64_t)(uint32_t)k.y * 0x94D049BB133111EBull ^
                     (uint64_t)(uint32_t)k.s * 0xD6E8FEB86659FD93ull ^ (uint64_t)(uint32_t)k.o * 0xA0761D6478BD642Full;
        h ^= h >> 29;
        h *= 0xE7037ED1A0B428DBull;
        return (size_t)(h ^ (h >> 32));
    }
};

// Location bin indices beyond this are garbage input (coordinates near float limits).
const double kMaxBinIndex = 1e6;
// Scale bins -32..31 keep their location bin width for the whole call (with the default
// factor-2 bins: scale ratios 2^-32..2^32); others compute it per vote.
const int kCachedScaleBins = 32;
// Up to this many orientation bins (0.35 degrees wide) keep their cos and sin for the call.
const int kCachedOrientationBins = 1024;

// The bin table starts at most this large (3 MB) and doubles when a call needs more.
const size_t kMaxInitialSlots = size_t(1) << 17;

/** The bins of one cluster() call: an open-addressing hash table from BinKey to the bin's
index (linear probing, at most half full), the keys in creation order, and the votes.
One per thread, reused across calls (and so across queries): after the first queries a
call allocates nothing. Only the slots a call used are cleared at the next call; after a
call that needed more than four times the usual table, its memory is released. */
struct HoughScratch
{
    //! A table slot: a key and its bin (-1: empty), side by side so a probe reads one line.
    struct Slot
    {
        BinKey key;
        int bin;
    };
    std::vector<Slot> slots;
    std::vector<size_t> used;   // slots taken in this call
    std::vector<BinKey> binKeys;
    std::vector<std::pair<int, int> > votes;  // (bin index, match index), in vote order
    std::vector<int> start, fill, grouped;
    std::vector<int> lastBin;   // per query keypoint: the last bin that counted it
    std::vector<Vec2d> orientCosSin;  // per orientation bin; cos > 1: not computed yet
    //! A bin worth a cluster, with what orders the clusters.
    struct Kept
    {
        int size;
        BinKey key;
        int bin;
        bool operator<(const Kept& b) const { return size != b.size ? size > b.size : key < b.key; }
    };
    std::vector<Kept> kept;

    //! Empties the table for a call expecting about `expectedBins` bins (it grows beyond).
    void reset(size_t expectedBins)
    {
        for (size_t i : used)
            slots[i].bin = -1;
        used.clear();
        size_t capacity = 64;
        while (capacity < 2 * expectedBins && capacity < kMaxInitialSlots)
            capacity *= 2;
        if (slots.size() > 4 * std::max(capacity, kMaxInitialSlots))
        {
            // After a much larger call, give the memory back (assign() would keep it).
            std::vector<Slot>().swap(slots);
            std::vector<std::pair<int, int> >().swap(votes);
            std::vector<int>().swap(grouped);
        }
        if (capacity > slots.size())
            slots.assign(capacity, Slot{ BinKey(), -1 });
        binKeys.clear();
        votes.clear();
    }
    //! The slot of `key`: its bin, or the empty slot where it would go.
    size_t slot(const BinKey& key) const
    {
        const size_t mask = slots.size() - 1;
        size_t i = BinKeyHash()(key) & mask;
        while (slots[i].bin >= 0 && !(slots[i].key == key))
            i = (i + 1) & mask;
        return i;
    }
    //! Opens a bin in the empty slot `i`; grows the table when it would pass half full.
    int open(size_t i, const BinKey& key)
    {
        const int bin = (int)binKeys.size();
        binKeys.push_back(key);
        slots[i] = Slot{ key, bin };
        used.push_back(i);
        if (2 * used.size() > slots.size())
            grow();
        return bin;
    }
    void grow()
    {
        slots.assign(slots.size() * 2, Slot{ BinKey(), -1 });
        used.clear();
        for (size_t b = 0; b < binKeys.size(); b++)
        {
            const size_t i = slot(binKeys[b]);
            slots[i] = Slot{ binKeys[b], (int)b };
            used.push_back(i);
        }
    }
};

/** This thread's scratch. Out of line on purpose: the caller keeps the reference, where
inline access to a thread_local of a shared library re-resolves its address
(__tls_get_addr) at every use, about once per vote. */
RECOG3D_NOINLINE HoughScratch& threadScratch()
{
    static thread_local HoughScratch scratch;
    return scratch;
}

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
        clusters.clear();
        CV_CheckEQ(viewKeypoints.size(), viewSizes.size(), "one size per view is required");
        HoughScratch& h = threadScratch();
        h.reset(std::min<size_t>(matches.size() * 16, (size_t)maxBinsPerView_ * viewKeypoints.size()));
        BinGeometry geometry(*this, h.orientCosSin);
        vote(queryKeypoints, matches, viewKeypoints, viewSizes, geometry, h);
        groupVotes(h);
        keepBins(queryKeypoints, matches, h);
        clusters.resize(h.kept.size());
        for (size_t k = 0; k < h.kept.size(); k++)
        {
            const HoughScratch::Kept& kept = h.kept[k];
            HoughCluster& c = clusters[k];
            c.view = kept.key.view;
            c.bin = Vec4i(kept.key.x, kept.key.y, kept.key.s, kept.key.o);
            c.matches.assign(h.grouped.begin() + h.start[kept.bin], h.grouped.begin() + h.start[kept.bin + 1]);
            c.similarity = geometry.binSimilarity(kept.key, viewSizes[kept.key.view]);
        }
    }

    double getOrientationBin() const CV_OVERRIDE { return orientationBin_; }
    void setOrientationBin(double degrees) CV_OVERRIDE
    {
        CV_Check(degrees, degrees > 0 && degrees <= 180 && std::abs(360. / degrees - cvRound(360. / degrees)) < 1e-9,
                 "orientationBin must divide 360 degrees");
        orientationBin_ = degrees;
    }
    double getScaleBin() const CV_OVERRIDE { return scaleBin_; }
    void setScaleBin(double factor) CV_OVERRIDE
    {
        CV_Check(factor, factor > 1, "scaleBin must be > 1");
        scaleBin_ = factor;
    }
    double getLocationBin() const CV_OVERRIDE { return locationBin_; }
    void setLocationBin(double fraction) CV_OVERRIDE
    {
        CV_Check(fraction, fraction > 0, "locationBin must be positive");
        locationBin_ = fraction;
    }
    int getMinVotes() const CV_OVERRIDE { return minVotes_; }
    void setMinVotes(int votes) CV_OVERRIDE
    {
        CV_CheckGE(votes, 1, "minVotes must be at least 1");
        minVotes_ = votes;
    }

    int getMaxBinsPerView() const CV_OVERRIDE { return maxBinsPerView_; }
    void setMaxBinsPerView(int n) CV_OVERRIDE
    {
        CV_CheckGE(n, 1, "maxBinsPerView must be at least 1");
        maxBinsPerView_ = n;
    }

    void write(FileStorage& fs) const CV_OVERRIDE
    {
        writeFormatHeader(fs, getDefaultName(), 1);
        fs << "orientationBin" << orientationBin_ << "scaleBin" << scaleBin_ << "locationBin" << locationBin_
           << "minVotes" << minVotes_ << "maxBinsPerView" << maxBinsPerView_;
    }

    //! The strong guarantee: read into a copy, taken only when every value is valid.
    void read(const FileNode& fn) CV_OVERRIDE { readAtomically(*this, fn); }
    //! read() without the guarantee: assigns as it goes.
    void readParameters(const FileNode& fn)
    {
        checkFormatHeader(fn, getDefaultName(), 1);
        double o = orientationBin_, s = scaleBin_, l = locationBin_;
        int v = minVotes_;
        readOptional(fn, "orientationBin", o);
        readOptional(fn, "scaleBin", s);
        readOptional(fn, "locationBin", l);
        readOptional(fn, "minVotes", v);
        int maxBins = maxBinsPerView_;
        readOptional(fn, "maxBinsPerView", maxBins);
        setOrientationBin(o);
        setScaleBin(s);
        setLocationBin(l);
        setMinVotes(v);
        setMaxBinsPerView(maxBins);
    }

private:
    /** The bins' geometry for one call: the location bin width of a scale bin and the
    cos and sin of an orientation bin's centre, each computed once per bin met (every
    match needs two of each). */
    class BinGeometry
    {
    public:
        BinGeometry(const SimilarityHoughImpl& hough, std::vector<Vec2d>& orientCosSin)
            : hough_(hough), nOrient_(cvRound(360. / hough.orientationBin_)),
              cacheOrientations_(nOrient_ <= kCachedOrientationBins), orientCosSin_(orientCosSin)
        {
            std::fill(binPowers_, binPowers_ + 2 * kCachedScaleBins, -1.);
            orientCosSin_.assign(cacheOrientations_ ? nOrient_ : 0, Vec2d(2., 2.));
        }
        int orientationBins() const { return nOrient_; }
        //! scaleBin^(bs + 0.5): the location bin width of scale bin bs over the view size.
        double scalePower(int bs)
        {
            if (bs < -kCachedScaleBins || bs >= kCachedScaleBins)
                return std::pow(hough_.scaleBin_, bs + 0.5);
            double& p = binPowers_[bs + kCachedScaleBins];
            if (p < 0)
                p = std::pow(hough_.scaleBin_, bs + 0.5);
            return p;
        }
        //! cos and sin of the centre of orientation bin bo.
        const Vec2d& orientationCosSin(int bo)
        {
            Vec2d& cs = cacheOrientations_ ? orientCosSin_[bo] : uncached_;
            if (!cacheOrientations_ || cs[0] > 1.)
            {
                const double theta = (bo + 0.5) * hough_.orientationBin_ * CV_PI / 180.;
                cs = Vec2d(std::cos(theta), std::sin(theta));
            }
            return cs;
        }
        //! The similarity of a bin's centre: query = S * view.
        Matx33d binSimilarity(const BinKey& key, Size viewSize)
        {
            const double maxDim = std::max(viewSize.width, viewSize.height);
            const double scale = scalePower(key.s);
            const double width = hough_.locationBin_ * maxDim * scale;
            const Vec2d& cs = orientationCosSin(key.o);
            Matx33d S(scale * cs[0], -scale * cs[1], 0, scale * cs[1], scale * cs[0], 0, 0, 0, 1);
            const Point2d centre((viewSize.width - 1) * 0.5, (viewSize.height - 1) * 0.5);
            S(0, 2) = (key.x + 0.5) * width - (S(0, 0) * centre.x + S(0, 1) * centre.y);
            S(1, 2) = (key.y + 0.5) * width - (S(1, 0) * centre.x + S(1, 1) * centre.y);
            return S;
        }

    private:
        const SimilarityHoughImpl& hough_;
        const int nOrient_;
        const bool cacheOrientations_;
        double binPowers_[2 * kCachedScaleBins];
        std::vector<Vec2d>& orientCosSin_;  // per orientation bin; cos > 1: not computed yet
        Vec2d uncached_;
    };

    /** Each usable match votes into the 16 bins nearest its predicted pose (two per dimension);
    the votes go to h.votes as (bin, match), in match order. A view that holds maxBinsPerView
    bins takes votes into those bins only (a warning counts the votes dropped). */
    void vote(const std::vector<KeyPoint>& queryKeypoints, const std::vector<DMatch>& matches,
              const std::vector<std::vector<KeyPoint> >& viewKeypoints, const std::vector<Size>& viewSizes,
              BinGeometry& geometry, HoughScratch& h) const
    {
        const int nOrient = geometry.orientationBins();
        const double logScaleBin = std::log(scaleBin_);
        std::vector<int> binsOfView(viewKeypoints.size(), 0);
        size_t refused = 0;
        for (size_t i = 0; i < matches.size(); i++)
        {
            const DMatch& m = matches[i];
            if (m.imgIdx < 0 || (size_t)m.imgIdx >= viewKeypoints.size())
                CV_Error_(Error::StsOutOfRange, ("match %d: imgIdx %d is not a view (%d views)", (int)i, m.imgIdx,
                                                 (int)viewKeypoints.size()));
            checkMatch(m, i, queryKeypoints.size(), viewKeypoints[m.imgIdx].size());
            const KeyPoint& q = queryKeypoints[m.queryIdx];
            const KeyPoint& t = viewKeypoints[m.imgIdx][m.trainIdx];
            if (!isUsable(q) || !isUsable(t))
                continue;
            const Size vs = viewSizes[m.imgIdx];
            const double maxDim = std::max(vs.width, vs.height);
            const double scale = (double)q.size / t.size;
            const double theta = wrapDegrees(keypointAngle(q) - keypointAngle(t));
            // Predicted position of the view image's centre in the query.
            const Matx33d S = similarityMatrix(scale, theta * CV_PI / 180., 0, 0);
            const Point2d c((vs.width - 1) * 0.5, (vs.height - 1) * 0.5);
            const Point2d d(c.x - t.pt.x, c.y - t.pt.y);
            const Point2d p(q.pt.x + S(0, 0) * d.x + S(0, 1) * d.y, q.pt.y + S(1, 0) * d.x + S(1, 1) * d.y);

            // Nearest two bins in each dimension: floor(v - 0.5) and the one above.
            const double vs_ = std::log(scale) / logScaleBin;
            const double vo = theta / orientationBin_;
            const int s0 = (int)std::floor(vs_ - 0.5);
            const int o0 = (int)std::floor(vo - 0.5);
            int orient[2];
            for (int dor = 0; dor < 2; dor++)
            {
                orient[dor] = (o0 + dor) % nOrient;
                if (orient[dor] < 0)
                    orient[dor] += nOrient;
            }
            for (int ds = 0; ds < 2; ds++)
            {
                const int bs = s0 + ds;
                const double width = locationBin_ * maxDim * geometry.scalePower(bs);
                const double vx = p.x / width, vy = p.y / width;
                if (!(std::abs(vx) < kMaxBinIndex && std::abs(vy) < kMaxBinIndex))
                    continue;
                const int x0 = (int)std::floor(vx - 0.5), y0 = (int)std::floor(vy - 0.5);
                for (int dx = 0; dx < 2; dx++)
                    for (int dy = 0; dy < 2; dy++)
                        for (int dor = 0; dor < 2; dor++)
                        {
                            const BinKey key{ m.imgIdx, x0 + dx, y0 + dy, bs, orient[dor] };
                            const size_t at = h.slot(key);
                            int bin = h.slots[at].bin;
                            if (bin < 0)
                            {
                                if (binsOfView[m.imgIdx] >= maxBinsPerView_)
                                {
                                    refused++;
                                    continue;
                                }
                                bin = h.open(at, key);
                                binsOfView[m.imgIdx]++;
                            }
                            h.votes.emplace_back(bin, (int)i);
                        }
            }
        }
        if (refused)
            CV_LOG_WARNING(NULL, "recog3d: SimilarityHough: a view reached maxBinsPerView (" << maxBinsPerView_ << "); "
                                 << refused << " votes for new bins were dropped");
    }

    /** Groups the votes by bin with a counting sort: bin b's matches are
    h.grouped[h.start[b] .. h.start[b + 1]), in vote order (ascending match). */
    static void groupVotes(HoughScratch& h)
    {
        const int nBins = (int)h.binKeys.size();
        h.start.assign(nBins + 1, 0);
        for (const std::pair<int, int>& v : h.votes)
            h.start[v.first + 1]++;
        for (int b = 0; b < nBins; b++)
            h.start[b + 1] += h.start[b];
        h.grouped.resize(h.votes.size());
        h.fill.assign(h.start.begin(), h.start.end() - 1);
        for (const std::pair<int, int>& v : h.votes)
            h.grouped[h.fill[v.first]++] = v.second;
    }

    //! h.kept: the bins with minVotes_ distinct query keypoints, most votes first, ties by key.
    void keepBins(const std::vector<KeyPoint>& queryKeypoints, const std::vector<DMatch>& matches,
                  HoughScratch& h) const
    {
        h.kept.clear();
        h.lastBin.assign(queryKeypoints.size(), -1);
        for (int b = 0; b < (int)h.binKeys.size(); b++)
        {
            const int size = h.start[b + 1] - h.start[b];
            if (size < minVotes_ || distinctQueries(&h.grouped[h.start[b]], size, matches, b, h.lastBin) < minVotes_)
                continue;
            h.kept.push_back(HoughScratch::Kept{ size, h.binKeys[b], b });
        }
        std::sort(h.kept.begin(), h.kept.end());
    }

    /** Distinct query keypoints among the matches `idx` of bin `bin`; `lastBin` (one entry
    per query keypoint) remembers the last bin that counted each, so bins are counted in
    increasing order without clearing it. */
    static int distinctQueries(const int* idx, int size, const std::vector<DMatch>& matches, int bin,
                               std::vector<int>& lastBin)
    {
        int n = 0;
        for (int i = 0; i < size; i++)
        {
            int& last = lastBin[matches[idx[i]].queryIdx];
            n += last != bin;
            last = bin;
        }
        return n;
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
