// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// Lowe's 4D Hough transform. A bin is (view, x, y, log-scale, orientation); the
// location bin width depends on the scale bin (0.25 x view size x bin scale),
// so a match computes its location bins once per scale bin it votes into.
// The votes are counted view by view, on a dense grid of the bins the view's
// matches reach (the usual case), else in an open-addressing table keyed by
// (x, y, log-scale, orientation); either is per thread and reused.
#include "precomp.hpp"
#include "geometry.hpp"
#include "persistence.hpp"

#include <opencv2/core/utils/logger.hpp>

#include <climits>

namespace cv {
namespace {

using namespace recog3d;

//! A bin (or a cell, below) of one view: location x, y, log-scale s and orientation o indices.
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

//! Multiply-xor hash of the four fields; the high bits are folded in for the table's mask.
struct BinKeyHash
{
    size_t operator()(const BinKey& k) const
    {
        const uint64_t a = (uint64_t)(uint32_t)k.x | (uint64_t)(uint32_t)k.y << 32;
        const uint64_t b = (uint64_t)(uint32_t)k.s | (uint64_t)(uint32_t)k.o << 32;
        uint64_t h = a * 0x9E3779B97F4A7C15ull ^ b * 0xBF58476D1CE4E5B9ull;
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
// Every match votes into 2 x 2 x 2 x 2 bins.
const int kVotesPerMatch = 16;
// A view votes on a dense grid when its votes span at most this many scale bins and its
// grid holds at most this many bins per vote; otherwise into a hash table.
const int kMaxGridScaleBins = 64;
const size_t kGridBinsPerVote = 8;

// A key table starts at most this large (2.5 MB) and doubles when a view needs more.
// Scratch arrays that grew beyond this (16 MB) are released after the call.
const size_t kMaxRetainedBytes = size_t(1) << 24;
const size_t kMaxInitialSlots = size_t(1) << 17;

/** An index of the bins of one view: an open-addressing hash table from
key to its index in creation order (linear probing, at most half full). Reused across
views and calls: only the slots the last view used are cleared, and after a view that
needed more than four times the usual table its memory is released. */
class KeyIndex
{
public:
    //! Empties the index for a view expecting about `expected` keys (it grows beyond).
    void reset(size_t expected)
    {
        for (size_t i : used_)
            slots_[i].index = -1;
        used_.clear();
        keys_.clear();
        size_t capacity = 16;
        while (capacity < 2 * expected && capacity < kMaxInitialSlots)
            capacity *= 2;
        if (slots_.size() > 4 * std::max(capacity, kMaxInitialSlots))
        {
            // After a much larger view, give the memory back (assign() would keep it).
            std::vector<Slot>().swap(slots_);
            std::vector<BinKey>().swap(keys_);
        }
        if (capacity > slots_.size())
            slots_.assign(capacity, Slot{ BinKey(), -1 });
    }
    int size() const { return (int)keys_.size(); }
    const BinKey& key(int index) const { return keys_[index]; }
    /** The index of `key`, added when new. `limit`: the most keys the index may hold;
    a new key beyond it is refused (-1). */
    int insert(const BinKey& key, int limit = INT_MAX)
    {
        const size_t i = slot(key);
        if (slots_[i].index >= 0)
            return slots_[i].index;
        if (size() >= limit)
            return -1;
        const int index = size();
        keys_.push_back(key);
        slots_[i] = Slot{ key, index };
        used_.push_back(i);
        if (2 * used_.size() > slots_.size())
            grow();
        return index;
    }

private:
    //! A table slot: a key and its index (-1: empty), side by side so a probe reads one line.
    struct Slot
    {
        BinKey key;
        int index;
    };
    //! The slot of `key`: its own, or the empty slot where it would go.
    size_t slot(const BinKey& key) const
    {
        const size_t mask = slots_.size() - 1;
        size_t i = BinKeyHash()(key) & mask;
        while (slots_[i].index >= 0 && !(slots_[i].key == key))
            i = (i + 1) & mask;
        return i;
    }
    void grow()
    {
        slots_.assign(slots_.size() * 2, Slot{ BinKey(), -1 });
        used_.clear();
        for (size_t k = 0; k < keys_.size(); k++)
        {
            const size_t i = slot(keys_[k]);
            slots_[i] = Slot{ keys_[k], (int)k };
            used_.push_back(i);
        }
    }

    std::vector<Slot> slots_;
    std::vector<size_t> used_;  // slots taken by the current view
    std::vector<BinKey> keys_;
};

/** The 16 bins of one match, nearest its predicted pose (two per dimension): per scale bin
s + ds, the lower location bins x[ds], y[ds] (none when out of range); o, the lower
orientation bin. */
struct MatchBins
{
    int s, o;
    int x[2], y[2];
    bool located[2];
};

/** One scale bin of a view's grid: the lower location bins x0..x1, y0..y1 of its matches
(the grid spans one more each way), the grid's row length and where the scale bin starts. */
struct GridBox
{
    int x0, x1, y0, y1;
    size_t width, rowStride, base;
    void cover(int x, int y)
    {
        x0 = std::min(x0, x);
        x1 = std::max(x1, x);
        y0 = std::min(y0, y);
        y1 = std::max(y1, y);
    }
};

//! A grid bin with minVotes votes: its key and its place in keptMatches.
struct GridKept
{
    BinKey key;
    int begin, size;
};

/** The scratch of one cluster() call. One per thread, reused across calls (and so across
queries): after the first queries a call allocates nothing but its output. After a call
that needed more than kMaxRetainedBytes of an array, that array is released. */
struct HoughScratch
{
    std::vector<std::pair<int, int> > viewMatches;  // (view, match) of each usable match
    std::vector<int> viewStart, byView;  // the usable matches of view v: byView[viewStart[v] .. viewStart[v + 1])
    std::vector<MatchBins> matchBins;  // the bins of each match of the view being voted
    // voteOnGrid(): the grid and its boxes, the kept bins
    std::vector<GridBox> boxes;
    std::vector<int> grid;
    std::vector<GridKept> gridKept;
    // voteIntoEveryBin(): the bins of the view and their votes, (bin, match) in match order
    KeyIndex bins;
    std::vector<std::pair<int, int> > votes;
    std::vector<int> start, fill, grouped;  // votes grouped by bin, see groupByKey()
    std::vector<int> lastBin;         // per query keypoint: the last bin that counted it
    int binsCounted = 0;              // bins given to enoughQueries() in this call
    std::vector<Vec2d> orientCosSin;  // per orientation bin; cos > 1: not computed yet
    //! A bin worth a cluster, with what orders the clusters; its matches are keptMatches[begin, begin + size).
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
    std::vector<Kept> kept, sortedKept;
    std::vector<uint64_t> sortKeys, sortBuffer;
    std::vector<int> keptMatches;

    void releaseLarge()
    {
        release(viewMatches);
        release(matchBins);
        release(grid);
        release(votes);
        release(grouped);
        release(keptMatches);
    }
    template <class T>
    static void release(std::vector<T>& v)
    {
        if (v.capacity() * sizeof(T) > kMaxRetainedBytes)
            std::vector<T>().swap(v);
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
        // `clusters` keeps its elements until the end, so that a caller's vector, reused
        // from call to call, keeps the capacity of their match lists: no allocation per
        // cluster once it has grown. An exception leaves it empty, as before.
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
    //! cluster() without its guarantee for `clusters` on exceptions.
    void clusterInto(const std::vector<KeyPoint>& queryKeypoints, const std::vector<DMatch>& matches,
                     const std::vector<std::vector<KeyPoint> >& viewKeypoints, const std::vector<Size>& viewSizes,
                     std::vector<HoughCluster>& clusters) const
    {
        CV_CheckEQ(viewKeypoints.size(), viewSizes.size(), "one size per view is required");
        HoughScratch& h = threadScratch();
        groupByView(queryKeypoints, matches, viewKeypoints, h);
        BinGeometry geometry(*this, h.orientCosSin);
        h.kept.clear();
        h.keptMatches.clear();
        h.lastBin.assign(queryKeypoints.size(), -1);
        h.binsCounted = 0;
        size_t refused = 0;
        for (int v = 0; v < (int)viewKeypoints.size(); v++)
        {
            const View view{ v, h.byView.data() + h.viewStart[v], h.viewStart[v + 1] - h.viewStart[v], viewSizes[v] };
            // A bin counts distinct query keypoints, so a view needs minVotes matches for any.
            if (view.size < minVotes_)
                continue;
            h.matchBins.resize(view.size);
            for (int k = 0; k < view.size; k++)
            {
                const DMatch& m = matches[view.idx[k]];
                h.matchBins[k] =
                    predict(queryKeypoints[m.queryIdx], viewKeypoints[v][m.trainIdx], view.imageSize, geometry);
            }
            // The grid when it is small and the bin cap cannot bind (it counts the bins in vote order).
            if ((size_t)view.size * kVotesPerMatch > (size_t)maxBinsPerView_ || !voteOnGrid(view, matches, geometry, h))
                refused += voteIntoEveryBin(view, matches, geometry, h);
        }
        if (refused)
            CV_LOG_WARNING(NULL, "recog3d: SimilarityHough: a view reached maxBinsPerView (" << maxBinsPerView_ << "); "
                                 << refused << " votes for new bins were dropped");
        sortKept(h);
        clusters.resize(h.kept.size());
        for (size_t k = 0; k < h.kept.size(); k++)
        {
            const HoughScratch::Kept& kept = h.kept[k];
            HoughCluster& c = clusters[k];
            c.view = kept.view;
            c.bin = Vec4i(kept.key.x, kept.key.y, kept.key.s, kept.key.o);
            c.matches.assign(h.keptMatches.begin() + kept.begin, h.keptMatches.begin() + kept.begin + kept.size);
            c.similarity = geometry.binSimilarity(kept.key, viewSizes[kept.view]);
        }
        h.releaseLarge();
    }

    /** The bins' geometry for one call: the location bin width of a scale bin and the
    cos and sin of an orientation bin's centre, each computed once per bin met (every
    match needs two of each). */
    class BinGeometry
    {
    public:
        BinGeometry(const SimilarityHoughImpl& hough, std::vector<Vec2d>& orientCosSin)
            : hough_(hough), nOrient_(cvRound(360. / hough.orientationBin_)),
              logScaleBin_(std::log(hough.scaleBin_)), cacheOrientations_(nOrient_ <= kCachedOrientationBins),
              orientCosSin_(orientCosSin)
        {
            std::fill(binPowers_, binPowers_ + 2 * kCachedScaleBins, -1.);
            orientCosSin_.assign(cacheOrientations_ ? nOrient_ : 0, Vec2d(2., 2.));
        }
        int orientationBins() const { return nOrient_; }
        //! ln(scaleBin).
        double logScaleBin() const { return logScaleBin_; }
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
        const double logScaleBin_;
        const bool cacheOrientations_;
        double binPowers_[2 * kCachedScaleBins];
        std::vector<Vec2d>& orientCosSin_;  // per orientation bin; cos > 1: not computed yet
        Vec2d uncached_;
    };

    /** Sorts h.kept: most votes first, then by view and bin key. When the call's ranges allow
    (the usual case), each bin is one 64-bit number: the fields, offset by their minima, from
    the most significant down, and last its index in h.kept (so no two are equal), sorted by
    radixSort(). */
    static void sortKept(HoughScratch& h)
    {
        const int n = (int)h.kept.size();
        if (n < 2)
            return;
        int lo[6], hi[6];
        std::fill(lo, lo + 6, INT_MAX);
        std::fill(hi, hi + 6, INT_MIN);
        for (const HoughScratch::Kept& k : h.kept)
        {
            const int f[6] = { -k.size, k.view, k.key.x, k.key.y, k.key.s, k.key.o };
            for (int j = 0; j < 6; j++)
            {
                lo[j] = std::min(lo[j], f[j]);
                hi[j] = std::max(hi[j], f[j]);
            }
        }
        int bits[7], total = 0;
        for (int j = 0; j < 7; j++)
        {
            const uint64_t range = j < 6 ? (uint64_t)((int64_t)hi[j] - lo[j]) : (uint64_t)n - 1;
            bits[j] = 0;
            while (bits[j] < 64 && (range >> bits[j]) != 0)
                bits[j]++;
            total += bits[j];
        }
        if (total > 64)
        {
            std::sort(h.kept.begin(), h.kept.end());
            return;
        }
        h.sortKeys.resize(n);
        for (int i = 0; i < n; i++)
        {
            const HoughScratch::Kept& k = h.kept[i];
            const int f[7] = { -k.size, k.view, k.key.x, k.key.y, k.key.s, k.key.o, i };
            uint64_t key = 0;
            for (int j = 0; j < 7; j++)
                key = bits[j] ? key << bits[j] | (uint64_t)((int64_t)f[j] - (j < 6 ? lo[j] : 0)) : key;
            h.sortKeys[i] = key;
        }
        radixSort(h.sortKeys, total, h.sortBuffer);
        h.sortedKept.resize(n);
        const uint64_t indexMask = bits[6] == 64 ? ~(uint64_t)0 : (((uint64_t)1 << bits[6]) - 1);
        for (int i = 0; i < n; i++)
            h.sortedKept[i] = h.kept[h.sortKeys[i] & indexMask];
        h.kept.swap(h.sortedKept);
    }

    /** Sorts keys below 2^bits ascending: least significant byte first, a stable counting sort
    per byte (`buffer` is scratch). */
    static void radixSort(std::vector<uint64_t>& keys, int bits, std::vector<uint64_t>& buffer)
    {
        buffer.resize(keys.size());
        for (int shift = 0; shift < bits; shift += 8)
        {
            size_t count[257] = { 0 };
            for (uint64_t k : keys)
                count[((k >> shift) & 255) + 1]++;
            for (int d = 0; d < 256; d++)
                count[d + 1] += count[d];
            for (uint64_t k : keys)
                buffer[count[(k >> shift) & 255]++] = k;
            keys.swap(buffer);
        }
    }

    //! The usable matches of one view: matches[idx[0 .. size)], ascending.
    struct View
    {
        int index;
        const int* idx;
        int size;
        Size imageSize;
    };

    /** Checks every match (an exception names the first bad one) and groups the usable ones
    by view, each view's in match order. */
    static void groupByView(const std::vector<KeyPoint>& queryKeypoints, const std::vector<DMatch>& matches,
                            const std::vector<std::vector<KeyPoint> >& viewKeypoints, HoughScratch& h)
    {
        const int nViews = (int)viewKeypoints.size();
        h.viewMatches.clear();
        for (size_t i = 0; i < matches.size(); i++)
        {
            const DMatch& m = matches[i];
            if (m.imgIdx < 0 || m.imgIdx >= nViews)
                CV_Error_(Error::StsOutOfRange,
                          ("match %d: imgIdx %d is not a view (%d views)", (int)i, m.imgIdx, nViews));
            checkMatch(m, i, queryKeypoints.size(), viewKeypoints[m.imgIdx].size());
            if (isUsable(queryKeypoints[m.queryIdx]) && isUsable(viewKeypoints[m.imgIdx][m.trainIdx]))
                h.viewMatches.emplace_back(m.imgIdx, (int)i);
        }
        groupByKey(h.viewMatches, nViews, h.viewStart, h.byView, h.fill);
    }

    /** (int)std::floor(v) for v within int's range, without the library's floor: truncation
    toward zero, one less for a negative non-integer. */
    static int floorToInt(double v)
    {
        const int i = (int)v;
        return i - (v < i);
    }

    //! The bins of match m, whose keypoints are usable.
    MatchBins predict(const KeyPoint& q, const KeyPoint& t, Size vs, BinGeometry& geometry) const
    {
        const int nOrient = geometry.orientationBins();
        const double maxDim = std::max(vs.width, vs.height);
        const double scale = (double)q.size / t.size;
        const double theta = wrapDegrees(keypointAngle(q) - keypointAngle(t));
        // Predicted position of the view image's centre in the query.
        const Matx33d S = similarityMatrix(scale, theta * CV_PI / 180., 0, 0);
        const Point2d c((vs.width - 1) * 0.5, (vs.height - 1) * 0.5);
        const Point2d d(c.x - t.pt.x, c.y - t.pt.y);
        const Point2d p(q.pt.x + S(0, 0) * d.x + S(0, 1) * d.y, q.pt.y + S(1, 0) * d.x + S(1, 1) * d.y);

        // Nearest two bins in each dimension: floor(v - 0.5) and the one above.
        MatchBins b;
        b.s = floorToInt(std::log(scale) / geometry.logScaleBin() - 0.5);
        b.o = floorToInt(theta / orientationBin_ - 0.5);  // in [-nOrient / 2 - 1, nOrient / 2): theta < 180
        if (b.o < 0)
            b.o += nOrient;
        for (int ds = 0; ds < 2; ds++)
        {
            const double width = locationBin_ * maxDim * geometry.scalePower(b.s + ds);
            const double vx = p.x / width, vy = p.y / width;
            b.located[ds] = std::abs(vx) < kMaxBinIndex && std::abs(vy) < kMaxBinIndex;
            b.x[ds] = b.located[ds] ? floorToInt(vx - 0.5) : 0;
            b.y[ds] = b.located[ds] ? floorToInt(vy - 0.5) : 0;
        }
        return b;
    }

    /** Votes of one view on a dense grid, with the bins and votes of voteIntoEveryBin(); false
    (nothing done) when the view's bins span too large a grid. Each scale bin gets the box of
    location bins its matches vote into, times every orientation bin; a vote is an
    increment, and only the bins with minVotes votes then collect their matches, in match
    order. */
    bool voteOnGrid(const View& view, const std::vector<DMatch>& matches, BinGeometry& geometry, HoughScratch& h) const
    {
        // The scale bins the view's votes span.
        int sMin = INT_MAX, sMax = INT_MIN;
        for (const MatchBins& b : h.matchBins)
            for (int ds = 0; ds < 2; ds++)
                if (b.located[ds])
                {
                    sMin = std::min(sMin, b.s + ds);
                    sMax = std::max(sMax, b.s + ds);
                }
        if (sMin > sMax)
            return true;  // no match has a location bin
        if ((int64_t)sMax - sMin >= kMaxGridScaleBins)
            return false;

        // Per scale bin, the box of the matches' lower location bins, one bin wider each way up.
        const int nScales = sMax - sMin + 1, nOrient = geometry.orientationBins();
        h.boxes.assign(nScales, GridBox{ INT_MAX, INT_MIN, INT_MAX, INT_MIN, 0, 0, 0 });
        size_t located = 0;
        for (const MatchBins& b : h.matchBins)
            for (int ds = 0; ds < 2; ds++)
                if (b.located[ds])
                {
                    h.boxes[b.s + ds - sMin].cover(b.x[ds], b.y[ds]);
                    located++;
                }
        size_t total = 0;
        const size_t limit = kGridBinsPerVote * 8 * located;
        for (GridBox& box : h.boxes)
        {
            if (box.x0 > box.x1)
                continue;
            box.width = (size_t)(box.x1 - box.x0) + 2;
            box.rowStride = box.width * nOrient;
            box.base = total;
            total += ((size_t)(box.y1 - box.y0) + 2) * box.rowStride;
            if (total > limit)
                return false;
        }

        // Count the votes; then each bin with minVotes of them gets its place in keptMatches, held
        // in the grid as ~(fill position) (negative; the counts of the others stay).
        h.grid.assign(total, 0);
        forEachVote(h, sMin, nOrient, [&](int k, size_t bin) { (void)k; h.grid[bin]++; });
        h.gridKept.clear();
        size_t end = h.keptMatches.size();
        for (int si = 0; si < nScales; si++)
        {
            const GridBox& box = h.boxes[si];
            if (box.x0 > box.x1)
                continue;
            int* g = &h.grid[box.base];
            for (int y = box.y0; y <= box.y1 + 1; y++)
                for (int x = box.x0; x <= box.x1 + 1; x++)
                    for (int o = 0; o < nOrient; o++, g++)
                        if (*g >= minVotes_)
                        {
                            h.gridKept.push_back(GridKept{ BinKey{ x, y, sMin + si, o }, (int)end, *g });
                            end += *g;
                            *g = ~h.gridKept.back().begin;
                        }
        }
        h.keptMatches.resize(end);
        forEachVote(h, sMin, nOrient, [&](int k, size_t bin) {
            int& g = h.grid[bin];
            if (g < 0)
                h.keptMatches[~g--] = view.idx[k];  // ~(g - 1) is the next position
        });
        for (const GridKept& g : h.gridKept)
            keep(view.index, g.key, g.begin, g.size, matches, h);
        return true;
    }

    //! Calls f(k, grid index) for each vote of each match k of h.matchBins, in vote order.
    template <class F>
    static void forEachVote(const HoughScratch& h, int sMin, int nOrient, F f)
    {
        for (int k = 0; k < (int)h.matchBins.size(); k++)
        {
            const MatchBins& b = h.matchBins[k];
            const int o1 = b.o + 1 == nOrient ? 0 : b.o + 1;
            for (int ds = 0; ds < 2; ds++)
            {
                if (!b.located[ds])
                    continue;
                const GridBox& box = h.boxes[b.s + ds - sMin];
                const size_t corner =
                    box.base + (size_t)(b.y[ds] - box.y0) * box.rowStride + (size_t)(b.x[ds] - box.x0) * nOrient;
                for (int dx = 0; dx < 2; dx++)
                    for (int dy = 0; dy < 2; dy++)
                    {
                        const size_t at = corner + dy * box.rowStride + dx * nOrient;
                        f(k, at + b.o);
                        f(k, at + o1);
                    }
            }
        }
    }

    /** Votes of one view into each of its matches' 16 bins, in match order. Once the view holds
    maxBinsPerView bins, votes for new bins are dropped; returns how many. */
    size_t voteIntoEveryBin(const View& view, const std::vector<DMatch>& matches, BinGeometry& geometry,
                            HoughScratch& h) const
    {
        const int nOrient = geometry.orientationBins();
        h.bins.reset(std::min((size_t)view.size * kVotesPerMatch, (size_t)maxBinsPerView_));
        h.votes.clear();
        size_t refused = 0;
        for (int k = 0; k < view.size; k++)
        {
            const int i = view.idx[k];
            const MatchBins& b = h.matchBins[k];
            for (int ds = 0; ds < 2; ds++)
            {
                if (!b.located[ds])
                    continue;
                for (int dx = 0; dx < 2; dx++)
                    for (int dy = 0; dy < 2; dy++)
                        for (int dor = 0; dor < 2; dor++)
                        {
                            const BinKey key{ b.x[ds] + dx, b.y[ds] + dy, b.s + ds, (b.o + dor) % nOrient };
                            const int bin = h.bins.insert(key, maxBinsPerView_);
                            if (bin < 0)
                                refused++;
                            else
                                h.votes.emplace_back(bin, i);
                        }
            }
        }
        groupByKey(h.votes, h.bins.size(), h.start, h.grouped, h.fill);
        for (int bin = 0; bin < h.bins.size(); bin++)
        {
            if (h.start[bin + 1] - h.start[bin] < minVotes_)
                continue;
            const int begin = (int)h.keptMatches.size();
            h.keptMatches.insert(h.keptMatches.end(), h.grouped.begin() + h.start[bin],
                                 h.grouped.begin() + h.start[bin + 1]);
            keep(view.index, h.bins.key(bin), begin, h.start[bin + 1] - h.start[bin], matches, h);
        }
        return refused;
    }

    /** Groups (key, value) pairs by key with a counting sort: key k's values are
    out[start[k] .. start[k + 1]), in the pairs' order (`fill` is scratch). */
    static void groupByKey(const std::vector<std::pair<int, int> >& pairs, int nKeys, std::vector<int>& start,
                           std::vector<int>& out, std::vector<int>& fill)
    {
        start.assign(nKeys + 1, 0);
        for (const std::pair<int, int>& p : pairs)
            start[p.first + 1]++;
        for (int k = 0; k < nKeys; k++)
            start[k + 1] += start[k];
        out.resize(pairs.size());
        fill.assign(start.begin(), start.end() - 1);
        for (const std::pair<int, int>& p : pairs)
            out[fill[p.first]++] = p.second;
    }

    /** Keeps the bin whose `size` matches are h.keptMatches[begin ..) when they hold minVotes
    distinct query keypoints. */
    void keep(int view, const BinKey& key, int begin, int size, const std::vector<DMatch>& matches,
              HoughScratch& h) const
    {
        if (enoughQueries(&h.keptMatches[begin], size, matches, h.binsCounted++, h.lastBin))
            h.kept.push_back(HoughScratch::Kept{ size, view, key, begin });
    }

    /** Whether the matches `idx` of bin `bin` hold minVotes distinct query keypoints; `lastBin`
    (one entry per query keypoint) remembers the last bin that counted each, so bins are
    counted in increasing order without clearing it. */
    bool enoughQueries(const int* idx, int size, const std::vector<DMatch>& matches, int bin,
                       std::vector<int>& lastBin) const
    {
        int n = 0;
        for (int i = 0; i < size && n < minVotes_; i++)
        {
            int& last = lastBin[matches[idx[i]].queryIdx];
            n += last != bin;
            last = bin;
        }
        return n >= minVotes_;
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
