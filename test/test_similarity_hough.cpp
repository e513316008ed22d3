// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
#include "test_precomp.hpp"
#include "test_synthetic.hpp"

#include <map>
#include <set>
#include <tuple>

namespace opencv_test { namespace {

typedef std::set<std::vector<int> > BinSet;

BinSet binsOf(const std::vector<HoughCluster>& clusters)
{
    BinSet s;
    for (const HoughCluster& c : clusters)
        s.insert({ c.view, c.bin[0], c.bin[1], c.bin[2], c.bin[3] });
    return s;
}

// View 100x100 (centre 49.5, 49.5); a query keypoint of the same size and angle
// puts the view centre at the query keypoint's position (200, 100).
TEST(Recog3D_SimilarityHough, sixteen_votes_exact_bins)
{
    const std::vector<std::vector<KeyPoint> > views = { { KeyPoint(49.5f, 49.5f, 10.f, 0.f) } };
    const std::vector<Size> sizes = { Size(100, 100) };
    const std::vector<KeyPoint> query = { KeyPoint(200.f, 100.f, 10.f, 0.f) };
    const std::vector<DMatch> matches = { DMatch(0, 0, 0, 0.f) };
    std::vector<HoughCluster> clusters;
    SimilarityHough::create(30, 2, 0.25, 1)->cluster(query, matches, views, sizes, clusters);
    ASSERT_EQ(16u, clusters.size());
    // log2(scale) = 0 -> scale bins -1, 0; angle 0 -> orientation bins 11 (wrapped) and 0.
    // Scale bin 0 (scale sqrt 2): width 35.36 px -> x 5.66 -> bins 5, 6; y 2.83 -> 2, 3.
    // Scale bin -1 (scale 1/sqrt 2): width 17.68 px -> x 11.31 -> 10, 11; y 5.66 -> 5, 6.
    BinSet expected;
    for (int o : { 11, 0 })
        for (int d = 0; d < 2; d++)
        {
            expected.insert({ 0, 5 + d, 2, 0, o });
            expected.insert({ 0, 5 + d, 3, 0, o });
            expected.insert({ 0, 10 + d, 5, -1, o });
            expected.insert({ 0, 10 + d, 6, -1, o });
        }
    EXPECT_EQ(expected, binsOf(clusters));
    for (const HoughCluster& c : clusters)
        EXPECT_EQ(std::vector<int>{ 0 }, c.matches);
}

// minVotes counts distinct query keypoints, not matches; bins of equal size come in
// ascending (view, x, y, scale, orientation) order.
TEST(Recog3D_SimilarityHough, min_votes_counts_query_keypoints_and_ties_sort_by_bin)
{
    // Three training keypoints at one place: every match of a query keypoint there votes
    // into the same 16 bins.
    const std::vector<std::vector<KeyPoint> > views = { std::vector<KeyPoint>(3, KeyPoint(49.5f, 49.5f, 10.f, 0.f)) };
    const std::vector<Size> sizes = { Size(100, 100) };
    const std::vector<KeyPoint> query(3, KeyPoint(200.f, 100.f, 10.f, 0.f));
    std::vector<DMatch> matches = { DMatch(0, 0, 0, 0.f), DMatch(0, 1, 0, 0.f), DMatch(0, 2, 0, 0.f) };
    std::vector<HoughCluster> clusters;
    Ptr<SimilarityHough> hough = SimilarityHough::create(30, 2, 0.25, 3);
    hough->cluster(query, matches, views, sizes, clusters);
    EXPECT_TRUE(clusters.empty()) << "three matches of one query keypoint are one vote";
    matches.push_back(DMatch(1, 0, 0, 0.f));
    hough->cluster(query, matches, views, sizes, clusters);
    EXPECT_TRUE(clusters.empty()) << "two query keypoints";
    matches.push_back(DMatch(2, 0, 0, 0.f));
    hough->cluster(query, matches, views, sizes, clusters);
    ASSERT_EQ(16u, clusters.size());
    for (size_t k = 0; k < clusters.size(); k++)
    {
        EXPECT_EQ((std::vector<int>{ 0, 1, 2, 3, 4 }), clusters[k].matches);
        if (k > 0)
        {
            const Vec4i &a = clusters[k - 1].bin, &b = clusters[k].bin;
            EXPECT_TRUE(std::make_tuple(a[0], a[1], a[2], a[3]) < std::make_tuple(b[0], b[1], b[2], b[3]))
                << a << " before " << b;
        }
    }
}

TEST(Recog3D_SimilarityHough, orientation_wraps_around)
{
    const std::vector<std::vector<KeyPoint> > views = { { KeyPoint(49.5f, 49.5f, 10.f, 20.f) } };
    const std::vector<Size> sizes = { Size(100, 100) };
    const std::vector<DMatch> matches = { DMatch(0, 0, 0, 0.f) };
    std::vector<HoughCluster> clusters;
    Ptr<SimilarityHough> hough = SimilarityHough::create(30, 2, 0.25, 1);
    // Angle difference 10 - 20 = -10 degrees: nearest bin centres 345 (bin 11) and 15 (bin 0).
    hough->cluster({ KeyPoint(200.f, 100.f, 10.f, 10.f) }, matches, views, sizes, clusters);
    std::set<int> o;
    for (const HoughCluster& c : clusters)
        o.insert(c.bin[3]);
    EXPECT_EQ((std::set<int>{ 0, 11 }), o);
    // Difference 190 degrees = -170: centres 165 (bin 5) and 195 (bin 6).
    hough->cluster({ KeyPoint(200.f, 100.f, 10.f, 210.f) }, matches, views, sizes, clusters);
    o.clear();
    for (const HoughCluster& c : clusters)
        o.insert(c.bin[3]);
    EXPECT_EQ((std::set<int>{ 5, 6 }), o);
}

TEST(Recog3D_SimilarityHough, consistent_matches_form_the_top_cluster)
{
    // Five matches that agree on one similarity (scale 1.5, 40 degrees), three that do not.
    const Size viewSize(200, 100);
    std::vector<KeyPoint> train, query;
    std::vector<DMatch> matches;
    const double s = 1.5, a = 40 * CV_PI / 180.;
    const Matx33d S(s * std::cos(a), -s * std::sin(a), 300, s * std::sin(a), s * std::cos(a), 50, 0, 0, 1);
    const Point2f pts[5] = { Point2f(20, 20), Point2f(180, 30), Point2f(100, 50), Point2f(40, 90), Point2f(150, 80) };
    for (int i = 0; i < 5; i++)
    {
        const Vec3d q = S * Vec3d(pts[i].x, pts[i].y, 1);
        train.push_back(KeyPoint(pts[i], 8.f, 10.f * i));
        query.push_back(KeyPoint(Point2f((float)q[0], (float)q[1]), 12.f, 10.f * i + 40.f));
        matches.push_back(DMatch(i, i, 0, 0.f));
    }
    for (int i = 0; i < 3; i++)
    {
        train.push_back(KeyPoint(Point2f(10.f + 50 * i, 60.f), 8.f, 0.f));
        query.push_back(KeyPoint(Point2f(50.f + 100 * i, 400.f - 90 * i), 8.f * (i + 6), 100.f * i + 130));
        matches.push_back(DMatch(5 + i, 5 + i, 0, 0.f));
    }
    std::vector<HoughCluster> clusters;
    SimilarityHough::create()->cluster(query, matches, { train }, { viewSize }, clusters);
    ASSERT_FALSE(clusters.empty());
    EXPECT_EQ((std::vector<int>{ 0, 1, 2, 3, 4 }), clusters[0].matches);
    for (size_t k = 1; k < clusters.size(); k++)
        EXPECT_LE(clusters[k].matches.size(), clusters[k - 1].matches.size());
    // Each match votes for its two nearest bins, so the (tied) top bin's centre is within one
    // bin of the truth: scale within a factor 2, angle within 30 degrees.
    const Matx33d& Sb = clusters[0].similarity;
    const double sb = std::sqrt(Sb(0, 0) * Sb(0, 0) + Sb(1, 0) * Sb(1, 0));
    const double ab = std::atan2(Sb(1, 0), Sb(0, 0));
    EXPECT_LT(std::abs(std::log2(sb / s)), 1. + 1e-9);
    EXPECT_LT(std::abs(ab - a) * 180. / CV_PI, 30. + 1e-9);
}

TEST(Recog3D_SimilarityHough, bad_input)
{
    const std::vector<std::vector<KeyPoint> > views = { { KeyPoint(10.f, 10.f, 5.f, 0.f) } };
    const std::vector<Size> sizes = { Size(50, 50) };
    std::vector<HoughCluster> clusters;
    Ptr<SimilarityHough> hough = SimilarityHough::create(30, 2, 0.25, 1);
    // A throwing call leaves the clusters empty, whatever they held before.
    clusters.assign(2, HoughCluster());
    EXPECT_THROW(hough->cluster({ KeyPoint(1.f, 1.f, 5.f) }, { DMatch(0, 0, 1, 0.f) }, views, sizes, clusters),
                 cv::Exception);
    EXPECT_TRUE(clusters.empty());
    clusters.assign(2, HoughCluster());
    EXPECT_THROW(hough->cluster({ KeyPoint(1.f, 1.f, 5.f) }, { DMatch(0, 3, 0, 0.f) }, views, sizes, clusters),
                 cv::Exception);
    EXPECT_TRUE(clusters.empty());
    clusters.assign(2, HoughCluster());
    EXPECT_THROW(hough->cluster({ KeyPoint(1.f, 1.f, 5.f) }, { DMatch(0, 0, 0, 0.f) }, views, {}, clusters),
                 cv::Exception);
    EXPECT_TRUE(clusters.empty());
    // Unusable keypoints (NaN position, zero or negative size) are skipped.
    const float nan = std::numeric_limits<float>::quiet_NaN();
    for (const KeyPoint& bad : { KeyPoint(nan, 1.f, 5.f), KeyPoint(1.f, 1.f, 0.f), KeyPoint(1.f, 1.f, -3.f) })
    {
        hough->cluster({ bad }, { DMatch(0, 0, 0, 0.f) }, views, sizes, clusters);
        EXPECT_TRUE(clusters.empty());
    }
    hough->cluster({}, {}, views, sizes, clusters);
    EXPECT_TRUE(clusters.empty());
    EXPECT_THROW(SimilarityHough::create(7), cv::Exception);
}

}} // namespace

namespace opencv_test { namespace {

using namespace recog3d_test;

/** The clusters of SimilarityHough::cluster() computed plainly, as its documentation states
them: every usable match votes into its 16 bins, in match order, one std::map of bins per
call; a view holding maxBinsPerView bins takes no new ones; the bins with minVotes distinct
query keypoints, most votes first, ties by (view, x, y, scale, orientation). The pose
arithmetic is written as the library writes it, so the bins agree bit for bit. */
std::vector<HoughCluster> referenceClusters(double orientationBin, double scaleBin, double locationBin, int minVotes,
                                            int maxBinsPerView, const std::vector<KeyPoint>& query,
                                            const std::vector<DMatch>& matches,
                                            const std::vector<std::vector<KeyPoint> >& views,
                                            const std::vector<Size>& sizes)
{
    typedef std::tuple<int, int, int, int, int> Key;  // view, x, y, s, o
    std::map<Key, std::vector<int> > bins;
    std::vector<int> binsOfView(views.size(), 0);
    const int nOrient = cvRound(360. / orientationBin);
    const auto usable = [](const KeyPoint& k) {
        return std::isfinite(k.pt.x) && std::isfinite(k.pt.y) && std::isfinite(k.size) && k.size > 0.f &&
               std::isfinite(k.angle);
    };
    for (size_t i = 0; i < matches.size(); i++)
    {
        const DMatch& m = matches[i];
        const KeyPoint &q = query[m.queryIdx], &t = views[m.imgIdx][m.trainIdx];
        if (!usable(q) || !usable(t))
            continue;
        const Size vs = sizes[m.imgIdx];
        const double maxDim = std::max(vs.width, vs.height);
        const double scale = (double)q.size / t.size;
        double theta = std::fmod((q.angle < 0.f ? 0. : q.angle) - (t.angle < 0.f ? 0. : t.angle) + 180., 360.);
        if (theta < 0)
            theta += 360.;
        theta -= 180.;
        const double c = scale * std::cos(theta * CV_PI / 180.), sn = scale * std::sin(theta * CV_PI / 180.);
        const double dx = (vs.width - 1) * 0.5 - t.pt.x, dy = (vs.height - 1) * 0.5 - t.pt.y;
        const double px = q.pt.x + c * dx + -sn * dy, py = q.pt.y + sn * dx + c * dy;
        const int s0 = (int)std::floor(std::log(scale) / std::log(scaleBin) - 0.5);
        const int o0 = (int)std::floor(theta / orientationBin - 0.5);
        for (int ds = 0; ds < 2; ds++)
        {
            const double width = locationBin * maxDim * std::pow(scaleBin, s0 + ds + 0.5);
            const double vx = px / width, vy = py / width;
            if (!(std::abs(vx) < 1e6 && std::abs(vy) < 1e6))
                continue;
            const int x0 = (int)std::floor(vx - 0.5), y0 = (int)std::floor(vy - 0.5);
            for (int bx = x0; bx <= x0 + 1; bx++)
                for (int by = y0; by <= y0 + 1; by++)
                    for (int bo = o0; bo <= o0 + 1; bo++)
                    {
                        const Key key(m.imgIdx, bx, by, s0 + ds, (bo % nOrient + nOrient) % nOrient);
                        auto it = bins.find(key);
                        if (it == bins.end())
                        {
                            if (binsOfView[m.imgIdx] >= maxBinsPerView)
                                continue;
                            binsOfView[m.imgIdx]++;
                            it = bins.emplace(key, std::vector<int>()).first;
                        }
                        it->second.push_back((int)i);
                    }
        }
    }
    std::vector<std::pair<Key, const std::vector<int>*> > kept;
    for (const auto& b : bins)
    {
        std::set<int> queries;
        for (int i : b.second)
            queries.insert(matches[i].queryIdx);
        if ((int)queries.size() >= minVotes)
            kept.emplace_back(b.first, &b.second);
    }
    std::stable_sort(kept.begin(), kept.end(), [](const std::pair<Key, const std::vector<int>*>& a,
                                                  const std::pair<Key, const std::vector<int>*>& b) {
        return a.second->size() > b.second->size();
    });
    std::vector<HoughCluster> out(kept.size());
    for (size_t k = 0; k < kept.size(); k++)
    {
        out[k].view = std::get<0>(kept[k].first);
        out[k].bin = Vec4i(std::get<1>(kept[k].first), std::get<2>(kept[k].first), std::get<3>(kept[k].first),
                           std::get<4>(kept[k].first));
        out[k].matches = *kept[k].second;
    }
    return out;
}

/** Seeded inputs: 1-6 views of random keypoints, a query with one consistent object in view 0
among random matches, and now and then unusable keypoints, angle-less query keypoints and
repeated matches. */
void randomVotingInput(RNG& rng, int trial, std::vector<KeyPoint>& query, std::vector<DMatch>& matches,
                       std::vector<std::vector<KeyPoint> >& views, std::vector<Size>& sizes)
{
    // One draw per statement: the order of a call's arguments is the compiler's choice.
    const auto keypoint = [&rng](float width, float height, bool angleLess) {
        const float x = rng.uniform(0.f, width), y = rng.uniform(0.f, height);
        const float size = (float)std::exp(rng.uniform(0., 3.));
        return KeyPoint(x, y, size, angleLess ? -1.f : rng.uniform(0.f, 360.f));
    };
    const int nViews = 1 + rng.uniform(0, 6);
    views.assign(nViews, std::vector<KeyPoint>());
    sizes.resize(nViews);
    for (int v = 0; v < nViews; v++)
    {
        const int w = rng.uniform(50, 800);
        sizes[v] = Size(w, rng.uniform(50, 800));
        const int n = rng.uniform(1, 300);
        for (int i = 0; i < n; i++)
            views[v].push_back(keypoint((float)sizes[v].width, (float)sizes[v].height, false));
        if (trial % 13 == 0)
            views[v][0].size = 0;
    }
    query.clear();
    const int nq = rng.uniform(1, 1500);
    for (int i = 0; i < nq; i++)
        query.push_back(keypoint(1000.f, 1000.f, trial % 17 == 3));
    matches.clear();
    const int nm = rng.uniform(0, 3000);
    const double s = std::exp(rng.uniform(-1., 1.)), th = rng.uniform(0., 360.);
    const double c = std::cos(th * CV_PI / 180), sn = std::sin(th * CV_PI / 180);
    for (int i = 0; i < nm; i++)
    {
        const int v = rng.uniform(0, nViews);
        const int t = rng.uniform(0, (int)views[v].size());
        const int q = rng.uniform(0, nq);
        if (v == 0 && i % 3 == 0)
        {
            const KeyPoint& k = views[0][t];
            query[q].size = (float)(k.size * s * (1 + rng.gaussian(0.05)));
            query[q].angle = (float)std::fmod(k.angle + th + rng.gaussian(5) + 360, 360.);
            const double nx = rng.gaussian(2), ny = rng.gaussian(2);
            query[q].pt = Point2f((float)(300 + s * (c * k.pt.x - sn * k.pt.y) + nx),
                                  (float)(300 + s * (sn * k.pt.x + c * k.pt.y) + ny));
        }
        matches.push_back(DMatch(q, t, v, 0.f));
    }
    if (trial % 19 == 7 && nm > 0)
        for (int r = 0; r < 50; r++)
            matches.push_back(matches[r % nm]);
}

void expectSameClusters(const std::vector<HoughCluster>& expected, const std::vector<HoughCluster>& actual,
                        const std::string& what)
{
    ASSERT_EQ(expected.size(), actual.size()) << what;
    for (size_t k = 0; k < expected.size(); k++)
    {
        ASSERT_EQ(expected[k].view, actual[k].view) << what << ", cluster " << k;
        ASSERT_EQ(expected[k].bin, actual[k].bin) << what << ", cluster " << k;
        ASSERT_EQ(expected[k].matches, actual[k].matches) << what << ", cluster " << k;
    }
}

// The grid, the hash table and the bin cap give the bins and votes of the plain definition,
// bin for bin and match for match, over seeded inputs and bin sizes (0.5-degree bins: a grid
// too large, so the hash table; a cap below 16 votes per match: the hash table in vote order,
// binding or not).
TEST(Recog3D_SimilarityHough, votes_match_the_plain_definition)
{
    const double params[][4] = { { 30, 2, 0.25, 3 }, { 30, 2, 0.25, 1 }, { 120, 2, 0.25, 1 }, { 180, 2, 0.25, 2 },
                                 { 10, 1.2, 0.1, 3 }, { 45, 4, 1.0, 5 }, { 0.5, 1.01, 0.01, 2 } };
    RNG rng(12345);
    int binding = 0;
    // One vector through every trial, as a caller's loop keeps it: a call overwrites what the
    // previous one left (more clusters or fewer, longer match lists or shorter).
    std::vector<HoughCluster> reused;
    for (int trial = 0; trial < 84; trial++)
    {
        const double* p = params[trial % 7];
        std::vector<KeyPoint> query;
        std::vector<DMatch> matches;
        std::vector<std::vector<KeyPoint> > views;
        std::vector<Size> sizes;
        randomVotingInput(rng, trial, query, matches, views, sizes);
        Ptr<SimilarityHough> hough = SimilarityHough::create(p[0], p[1], p[2], (int)p[3]);
        const int cap = trial % 3 == 1 ? 16 * (int)matches.size() / (int)views.size() - 1 : 200000;
        if (trial % 3 == 2)
            hough->setMaxBinsPerView(std::max(1, 40 + trial));  // binds on most inputs
        else
            hough->setMaxBinsPerView(std::max(1, cap));
        const int maxBins = hough->getMaxBinsPerView();
        std::vector<HoughCluster> clusters;
        hough->cluster(query, matches, views, sizes, clusters);
        const std::vector<HoughCluster> expected =
            referenceClusters(p[0], p[1], p[2], (int)p[3], maxBins, query, matches, views, sizes);
        expectSameClusters(expected, clusters, cv::format("trial %d", trial));
        hough->cluster(query, matches, views, sizes, reused);
        expectSameClusters(clusters, reused, cv::format("trial %d, reused vector", trial));
        for (size_t k = 0; k < clusters.size(); k++)
            ASSERT_EQ(cv::norm(clusters[k].similarity, reused[k].similarity, NORM_INF), 0.) << "trial " << trial;
        binding += trial % 3 == 2 && !expected.empty();
    }
    EXPECT_GT(binding, 10);
}

// Bins far apart in every field (views 0 and 65536, location bins half a million apart)
// sort by votes, then view, then bin.
TEST(Recog3D_SimilarityHough, clusters_sort_at_extreme_views_and_bins)
{
    const int nViews = 65537;
    std::vector<std::vector<KeyPoint> > views(nViews);
    const std::vector<Size> sizes(nViews, Size(100, 100));
    views[0] = { KeyPoint(49.5f, 49.5f, 10.f, 0.f) };
    views[nViews - 1] = { KeyPoint(49.5f, 49.5f, 10.f, 90.f) };
    const std::vector<KeyPoint> query = { KeyPoint(-1.5e7f, -1.5e7f, 10.f, 0.f), KeyPoint(1.5e7f, 1.5e7f, 20.f, 0.f),
                                          KeyPoint(1e7f, -1e7f, 10.f, 45.f) };
    const std::vector<DMatch> matches = { DMatch(0, 0, 0, 0.f), DMatch(1, 0, nViews - 1, 0.f),
                                          DMatch(2, 0, 0, 0.f) };
    std::vector<HoughCluster> clusters;
    SimilarityHough::create(30, 2, 0.25, 1)->cluster(query, matches, views, sizes, clusters);
    ASSERT_EQ(48u, clusters.size());
    expectSameClusters(referenceClusters(30, 2, 0.25, 1, 200000, query, matches, views, sizes), clusters,
                       "extreme fields");
    EXPECT_LT(clusters.front().bin[0], -500000);
    EXPECT_EQ(nViews - 1, clusters.back().view);
}

// A view that reaches maxBinsPerView keeps voting into its existing bins only.
TEST(Recog3D_SimilarityHough, bin_cap_per_view)
{
    const PlaneScene s = makePlaneScene(Matx33d::eye(), 50, 400, 3);
    Ptr<SimilarityHough> hough = SimilarityHough::create(30, 2, 0.25, 1);
    std::vector<HoughCluster> all, capped;
    hough->cluster(s.query, s.matches, { s.train }, { s.trainSize }, all);
    ASSERT_GT(all.size(), 200u);
    hough->setMaxBinsPerView(64);
    hough->cluster(s.query, s.matches, { s.train }, { s.trainSize }, capped);
    EXPECT_LE(capped.size(), 64u);
    ASSERT_FALSE(capped.empty());
    EXPECT_THROW(hough->setMaxBinsPerView(0), cv::Exception);
    EXPECT_EQ(64, throughFileStorage(hough, SimilarityHough::create())->getMaxBinsPerView());
}

}} // namespace
