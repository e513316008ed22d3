// example_recog3d_evaluate_geometry: two-view geometry against ground truth. For each
// pair of a pairs.csv set, image1 is the only training view and image2 the query; the
// recognizer's homographies (and the F of its two-plane check) are compared with the
// ground truth next to OpenCV's USAC_MAGSAC on the same matches.
#include <opencv2/recog3d.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/core/utils/filesystem.hpp>

#include "tool_common.hpp"

#include <algorithm>
#include <fstream>
#include <iomanip>
#include <iostream>

namespace {

using namespace recog3d_samples;

const char* kKeys =
    "{help h usage ? |      | print this help }"
    "{dataset        |      | folder with pairs.csv }"
    "{out            |      | output folder (created); per-pair figures go to OUT/pairs/ }"
    "{figures        | 1    | write the per-pair figures (0: no) }"
    "{h-threshold    | 3    | px: a match is consistent with a ground-truth H when its transfer error is below }"
    "{f-threshold    | 2    | px: a match is consistent with a ground-truth F when its Sampson error is below }"
    "{limit          | 0    | use only the first N pairs (0: all) }";

const char* kDefinitions =
    "Methods: lowe (the best detection's affinity), homography (its H1), homography3d (detections accepted by inlier\n"
    "fraction or by the two-plane check; F, R, t when the check passed), homography3d_ceres and\n"
    "homography3d_opengv (the same, with the pose refined by that backend, when this build has it), opencv_magsac\n"
    "(findHomography for kind H, findFundamentalMat for kind F, USAC_MAGSAC, on the same matches).\n"
    "Ground-truth-consistent matches: labelled inliers of the points file, else the ratio-test\n"
    "matches within h-threshold (transfer) / f-threshold (Sampson) of the ground-truth model.\n"
    "h_error: median |H x1 - H_gt x1| over labelled inlier points, else over a 10 px grid of\n"
    "image1 pixels that H_gt maps into image2. sampson: median Sampson distance (px) of the\n"
    "ground-truth-consistent matches to the method's F. precision: the method's inliers that\n"
    "are ground-truth-consistent, over its inliers; correct: their number (summed over pairs\n"
    "in the summary). eq7_error (pairs.csv): the two-plane self-consistency error of the best detection\n"
    "whenever a second homography was evaluated (consistent or not), relative_error the same over the\n"
    "planes' parallax (TwoPlaneResult::relativeError), own_sampson the median Sampson error\n"
    "(px) of its own H1 and H2 inliers against its F. matches (pairs.csv): the pair's ratio-test matches;\n"
    "consistent: those of them consistent\n"
    "with the ground-truth model, the most correct inliers a method can have. rot_err, t_err: degrees, relative pose\n"
    "against the cameras/ files (t: angle between translation directions).\n";

struct Pair
{
    std::string image1, image2, kind;
    cv::Matx33d model, K1, K2, R, t; // t in the first column
    bool hasModel = false, hasK = false, hasPose = false;
    std::vector<cv::Point2d> p1, p2;  // labelled correspondences
    std::vector<int> label;           // 1 = verified inlier
};

struct Row
{
    std::string method;
    bool success = false;
    double hError = std::nan(""), sampson = std::nan(""), precision = std::nan(""), rotErr = std::nan(""),
           tErr = std::nan(""), ms = 0, consistency = std::nan(""), relativeError = std::nan(""),
           ownSampson = std::nan("");
    int inliers = 0, correct = 0;
    bool has3D = false;
};

cv::Point2d mapH(const cv::Matx33d& H, const cv::Point2d& p)
{
    const cv::Vec3d v = H * cv::Vec3d(p.x, p.y, 1);
    return cv::Point2d(v[0] / v[2], v[1] / v[2]);
}

double sampson(const cv::Matx33d& F, const cv::Point2d& a, const cv::Point2d& b)
{
    const cv::Vec3d x1(a.x, a.y, 1), x2(b.x, b.y, 1);
    const cv::Vec3d Fx1 = F * x1, Ftx2 = F.t() * x2;
    const double r = x2.dot(Fx1);
    const double d = Fx1[0] * Fx1[0] + Fx1[1] * Fx1[1] + Ftx2[0] * Ftx2[0] + Ftx2[1] * Ftx2[1];
    return d > 0 ? std::abs(r) / std::sqrt(d) : std::numeric_limits<double>::infinity();
}

double median(std::vector<double> v)
{
    v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
    if (v.empty())
        return std::nan("");
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
}

double angleDeg(const cv::Vec3d& a, const cv::Vec3d& b)
{
    const double c = a.dot(b) / (cv::norm(a) * cv::norm(b));
    return std::acos(std::max(-1., std::min(1., c))) * 180. / CV_PI;
}

double rotationErrorDeg(const cv::Matx33d& R, const cv::Matx33d& Rgt)
{
    const cv::Matx33d D = R * Rgt.t();
    const double c = (D(0, 0) + D(1, 1) + D(2, 2) - 1) / 2;
    return std::acos(std::max(-1., std::min(1., c))) * 180. / CV_PI;
}

void readCamera(const std::string& path, cv::Matx33d& K, cv::Matx33d& R, cv::Vec3d& t)
{
    std::ifstream in(path);
    if (!in)
        CV_Error(cv::Error::StsError, "cannot open " + path);
    for (int i = 0; i < 9; i++)
        in >> K.val[i];
    for (int i = 0; i < 9; i++)
        in >> R.val[i];
    for (int i = 0; i < 3; i++)
        in >> t[i];
    if (!in)
        CV_Error(cv::Error::StsParseError, path + ": expected K (3 rows), R (3 rows), t (1 row)");
}

Pair readPair(const std::string& dir, const CsvRow& row)
{
    Pair p;
    p.image1 = joinPath(dir, row.at("image1"));
    p.image2 = joinPath(dir, row.at("image2"));
    p.kind = row.at("kind");
    if (p.kind != "H" && p.kind != "F")
        CV_Error(cv::Error::StsParseError, "pairs.csv: kind must be H or F, got '" + p.kind + "'");
    if (!row.at("model").empty())
    {
        p.model = readMatrixFile(joinPath(dir, row.at("model")));
        p.hasModel = true;
    }
    if (!row.at("K1").empty() && !row.at("K2").empty())
    {
        p.K1 = readMatrixFile(joinPath(dir, row.at("K1")));
        p.K2 = readMatrixFile(joinPath(dir, row.at("K2")));
        p.hasK = true;
        const std::string c1 = dir + "/cameras/" + stem(p.image1) + ".txt", c2 = dir + "/cameras/" + stem(p.image2) + ".txt";
        if (std::ifstream(c1) && std::ifstream(c2))
        {
            cv::Matx33d K, R1, R2;
            cv::Vec3d t1, t2;
            readCamera(c1, K, R1, t1);
            readCamera(c2, K, R2, t2);
            p.R = R2 * R1.t();
            const cv::Vec3d t = t2 - p.R * t1;
            p.t = cv::Matx33d(t[0], 0, 0, t[1], 0, 0, t[2], 0, 0);
            p.hasPose = true;
        }
    }
    if (!row.at("points").empty())
        for (const CsvRow& r : readCsv(joinPath(dir, row.at("points"))))
        {
            p.p1.emplace_back(std::stod(r.at("x1")), std::stod(r.at("y1")));
            p.p2.emplace_back(std::stod(r.at("x2")), std::stod(r.at("y2")));
            p.label.push_back(r.count("inlier") ? std::stoi(r.at("inlier")) : 1);
        }
    return p;
}

//! Is the correspondence (a, b) consistent with the ground truth of the pair?
bool consistent(const Pair& p, const cv::Point2d& a, const cv::Point2d& b, double hThr, double fThr)
{
    if (!p.hasModel)
        return false;
    if (p.kind == "H")
        return cv::norm(mapH(p.model, a) - b) < hThr;
    return sampson(p.model, a, b) < fThr;
}

//! One pair's matches and ground-truth references, shared by every method.
struct PairData
{
    Pair p;
    cv::Size size2;
    std::vector<cv::KeyPoint> kps;
    std::vector<cv::DMatch> matches;
    std::vector<cv::Point2d> m1, m2;      // matched points in image1 / image2
    std::vector<cv::Point2d> g1, g2;      // ground-truth-consistent correspondences
    std::vector<cv::Point2d> hErrPoints;  // where H errors are measured
    std::map<std::pair<int, int>, int> poolIndex; // (queryIdx, trainIdx) -> index into matches
    int consistentMatches = 0;            // matches consistent with the ground truth
    double hThr = 3, fThr = 2;

    //! Ground-truth-consistent share of the matches `idx`; `correct` receives their number.
    double precision(const std::vector<int>& idx, int& correct) const
    {
        if (!p.hasModel || idx.empty())
            return std::nan("");
        correct = 0;
        for (int i : idx)
            correct += consistent(p, m1[i], m2[i], hThr, fThr);
        return (double)correct / idx.size();
    }
    double hError(const cv::Matx33d& H) const
    {
        std::vector<double> e;
        for (const cv::Point2d& x : hErrPoints)
            e.push_back(cv::norm(mapH(H, x) - mapH(p.model, x)));
        return median(e);
    }
    double sampsonError(const cv::Matx33d& F) const
    {
        std::vector<double> e;
        for (size_t i = 0; i < g1.size(); i++)
            e.push_back(sampson(F, g1[i], g2[i]));
        return median(e);
    }
    void poseErrors(const cv::Matx33d& R, const cv::Vec3d& t, Row& r) const
    {
        if (!p.hasPose)
            return;
        r.rotErr = rotationErrorDeg(R, p.R);
        r.tErr = angleDeg(t, cv::Vec3d(p.t(0, 0), p.t(1, 0), p.t(2, 0)));
    }
};

//! Matches the pair with `rec` (image1 is its only view) and derives the ground-truth references.
PairData preparePair(const Pair& p, const cv::Mat& im1, const cv::Mat& im2, const cv::Ptr<cv::HoughRecognizer>& rec,
                     double hThr, double fThr)
{
    PairData d;
    d.p = p;
    d.size2 = im2.size();
    d.hThr = hThr;
    d.fThr = fThr;
    cv::Mat desc;
    rec->getDatabase()->detectAndCompute(im2, d.kps, desc);
    rec->getDatabase()->match(desc, d.matches);
    const std::vector<cv::KeyPoint>& view = rec->getDatabase()->viewKeypoints()[0];
    std::vector<cv::Point2d> c1, c2;  // the matches consistent with the ground truth
    for (size_t i = 0; i < d.matches.size(); i++)
    {
        const cv::DMatch& m = d.matches[i];
        d.m1.emplace_back(view[m.trainIdx].pt);
        d.m2.emplace_back(d.kps[m.queryIdx].pt);
        d.poolIndex[std::make_pair(m.queryIdx, m.trainIdx)] = (int)i;
        if (consistent(p, d.m1.back(), d.m2.back(), hThr, fThr))
        {
            c1.push_back(d.m1.back());
            c2.push_back(d.m2.back());
        }
    }
    d.consistentMatches = (int)c1.size();
    for (size_t i = 0; i < p.p1.size(); i++)
        if (p.label[i] == 1)
        {
            d.g1.push_back(p.p1[i]);
            d.g2.push_back(p.p2[i]);
        }
    if (d.g1.empty())
    {
        d.g1.swap(c1);
        d.g2.swap(c2);
    }
    if (p.kind == "H" && p.hasModel)
    {
        if (!d.g1.empty() && !p.p1.empty())
            d.hErrPoints = d.g1;
        else
            for (int y = 0; y < im1.rows; y += 10)
                for (int x = 0; x < im1.cols; x += 10)
                {
                    const cv::Point2d q = mapH(p.model, cv::Point2d(x, y));
                    if (q.x >= 0 && q.y >= 0 && q.x <= im2.cols - 1 && q.y <= im2.rows - 1)
                        d.hErrPoints.emplace_back(x, y);
                }
    }
    return d;
}

//! USAC_MAGSAC on the same matches: findHomography (kind H) or findFundamentalMat (kind F).
Row runMagsac(const PairData& d)
{
    Row r;
    r.method = "opencv_magsac";
    const Pair& p = d.p;
    const double s0 = nowMs();
    std::vector<uchar> mask;
    cv::Mat M;
    cv::setRNGSeed(0x5eed);
    if (d.m1.size() >= 8 || (p.kind == "H" && d.m1.size() >= 4))
        M = p.kind == "H" ? cv::findHomography(d.m1, d.m2, cv::USAC_MAGSAC, d.hThr, mask)
                          : cv::findFundamentalMat(d.m1, d.m2, cv::USAC_MAGSAC, 1.0, 0.999, mask);
    r.ms = nowMs() - s0;
    if (M.rows != 3 || M.cols != 3)
        return r;
    r.success = true;
    const cv::Matx33d G(M);
    std::vector<int> idx;
    for (size_t i = 0; i < mask.size(); i++)
        if (mask[i])
            idx.push_back((int)i);
    r.inliers = (int)idx.size();
    r.precision = d.precision(idx, r.correct);
    if (p.kind == "H")
    {
        r.hError = p.hasModel ? d.hError(G) : std::nan("");
        return r;
    }
    r.sampson = d.sampsonError(G);
    if (p.hasK && idx.size() >= 5)
    {
        const cv::Matx33d E = p.K2.t() * G * p.K1;
        std::vector<cv::Point2d> n1, n2;
        for (int i : idx)
        {
            n1.push_back(mapH(p.K1.inv(), d.m1[i]));
            n2.push_back(mapH(p.K2.inv(), d.m2[i]));
        }
        cv::Mat R, t;
        if (cv::recoverPose(cv::Mat(E), n1, n2, cv::Mat::eye(3, 3, CV_64F), R, t) > 0)
            d.poseErrors(cv::Matx33d(R), cv::Vec3d(t), r);
    }
    return r;
}

/** One recognizer method on the pair's matches, scored by its best detection. The
figure takes the first 3D-verified detection, else the first homography's inliers
(never the affine fit of "lowe": the picture labels them H1). */
Row runRecognizer(const cv::Ptr<cv::HoughRecognizer>& rec, const std::string& name, const PairData& d, Figure& fig)
{
    Row r;
    r.method = name;
    rec->setMethod(name == "lowe" ? cv::RECOG3D_LOWE
                                  : name == "homography" ? cv::RECOG3D_HOMOGRAPHY : cv::RECOG3D_HOMOGRAPHY_3D);
    rec->getTwoPlane()->setPoseRefinement(name == "homography3d_ceres"    ? cv::POSE_REFINE_CERES
                                          : name == "homography3d_opengv" ? cv::POSE_REFINE_OPENGV
                                                                          : cv::POSE_REFINE_NONE);
    const double s0 = nowMs();
    std::vector<cv::Detection> dets;
    rec->recognizeMatches(d.kps, d.matches, d.size2, dets);
    r.ms = nowMs() - s0;
    if (dets.empty())
        return r;
    const cv::Detection& det = dets[0];
    r.success = true;
    std::vector<int> idx;
    for (const cv::DMatch& m : det.inliers)
        idx.push_back(d.poolIndex.at(std::make_pair(m.queryIdx, m.trainIdx)));
    r.has3D = det.has3D && det.geometry.decision == cv::TWO_PLANE_CONSISTENT;
    if (det.has3D)
    {
        r.consistency = det.geometry.consistencyError;
        r.relativeError = det.geometry.relativeError;
        r.ownSampson = det.geometry.sampsonError;
    }
    const std::vector<int> idx2 = r.has3D ? det.geometry.inliers2 : std::vector<int>(); // indices into matches
    r.inliers = (int)(idx.size() + idx2.size());
    std::vector<int> both(idx);
    both.insert(both.end(), idx2.begin(), idx2.end());
    r.precision = d.precision(both, r.correct);
    if (d.p.kind == "H" && d.p.hasModel)
        r.hError = d.hError(det.transform);
    if (r.has3D)
    {
        r.sampson = d.sampsonError(det.geometry.F);
        if (det.geometry.hasPose)
            d.poseErrors(det.geometry.R, det.geometry.t, r);
    }
    if (name != "lowe" && ((r.has3D && !fig.hasF) || fig.a1.empty()))
    {
        fig = Figure();
        for (int i : idx)
        {
            fig.a1.push_back(d.m1[i]);
            fig.b1.push_back(d.m2[i]);
        }
        for (int i : idx2)
        {
            fig.a2.push_back(d.m1[i]);
            fig.b2.push_back(d.m2[i]);
        }
        fig.hasF = r.has3D;
        fig.F = det.geometry.F;
    }
    return r;
}

} // namespace

int main(int argc, char** argv)
{
    ArgvWithValues args;
    if (!args.parse(argc, argv, kKeys))
        return 1;
    argc = args.argc();  // later code reads argv too: let it see the --key=value form
    argv = args.argv();
    cv::CommandLineParser parser(argc, argv, kKeys);
    parser.about("Two-view geometry of recog3d against ground truth and USAC_MAGSAC.\n\n" + std::string(kDefinitions));
    const int helpRc = helpExitCode(parser, { "dataset", "out" });
    if (helpRc >= 0)
        return helpRc;
    const std::string dataset = parser.get<std::string>("dataset"), outDir = parser.get<std::string>("out");
    const double hThr = parser.get<double>("h-threshold"), fThr = parser.get<double>("f-threshold");
    const int limit = parser.get<int>("limit");
    if (!parser.check() || !(hThr > 0) || !(fThr > 0))
    {
        parser.printErrors();
        return 1;
    }
    const bool figures = parser.get<int>("figures") != 0;
    if (!cv::utils::fs::createDirectories(figures ? outDir + "/pairs" : outDir))
    {
        std::cerr << "error: cannot create the folder " << outDir << std::endl;
        return 1;
    }
    std::vector<std::string> methods = { "lowe", "homography", "homography3d" };
    if (cv::TwoPlaneEpipolarConsistency::isPoseRefinementAvailable(cv::POSE_REFINE_CERES))
        methods.push_back("homography3d_ceres");
    if (cv::TwoPlaneEpipolarConsistency::isPoseRefinementAvailable(cv::POSE_REFINE_OPENGV))
        methods.push_back("homography3d_opengv");
    methods.push_back("opencv_magsac");
    try
    {
        std::vector<CsvRow> rows = readCsv(dataset + "/pairs.csv");
        if (limit > 0 && (size_t)limit < rows.size())
            rows.resize(limit);
        std::ofstream out(outDir + "/pairs.csv");
        out << "image1,image2,kind,method,success,inliers,correct,has_3d,h_error,sampson,precision,rot_err,t_err,ms,"
               "eq7_error,relative_error,own_sampson,matches,consistent\n";
        std::map<std::string, std::vector<Row> > all;
        double prepMs = 0;
        for (size_t k = 0; k < rows.size(); k++)
        {
            const Pair p = readPair(dataset, rows[k]);
            const cv::Mat im1 = cv::imread(p.image1, cv::IMREAD_GRAYSCALE), im2 = cv::imread(p.image2, cv::IMREAD_GRAYSCALE);
            if (im1.empty() || im2.empty())
                CV_Error(cv::Error::StsError, "cannot read " + p.image1 + " or " + p.image2);
            const double t0 = nowMs();
            cv::Ptr<cv::HoughRecognizer> rec = cv::HoughRecognizer::create();
            rec->addView(im1, "image1");
            rec->train();
            if (p.hasK)
            {
                rec->setIntrinsics(p.K2);
                rec->setViewIntrinsics(0, p.K1);
            }
            const PairData d = preparePair(p, im1, im2, rec, hThr, fThr);
            prepMs += nowMs() - t0;
            Figure fig;
            for (const std::string& name : methods)
            {
                const Row r = name == "opencv_magsac" ? runMagsac(d) : runRecognizer(rec, name, d, fig);
                out << csvField(rows[k].at("image1")) << "," << csvField(rows[k].at("image2")) << "," << p.kind << ","
                    << r.method << "," << (r.success ? 1 : 0) << "," << r.inliers << "," << r.correct << "," << (r.has3D ? 1 : 0) << ","
                    << jsonNumber(r.hError) << "," << jsonNumber(r.sampson) << "," << jsonNumber(r.precision) << ","
                    << jsonNumber(r.rotErr) << "," << jsonNumber(r.tErr) << "," << jsonNumber(r.ms) << ","
                    << jsonNumber(r.consistency) << "," << jsonNumber(r.relativeError) << ","
                    << jsonNumber(r.ownSampson) << "," << d.matches.size() << ","
                    << (p.hasModel ? std::to_string(d.consistentMatches) : std::string("null")) << "\n";
                all[r.method].push_back(r);
            }
            if (figures)
                drawFigure(im1, im2, fig, outDir + "/pairs/" + stem(p.image1) + "__" + stem(p.image2) + ".jpg");
            std::cerr << "  pair " << k + 1 << "/" << rows.size() << ": " << stem(p.image1) << " / " << stem(p.image2)
                      << ", " << d.matches.size() << " matches, " << d.consistentMatches
                      << " of them consistent with the ground truth, " << d.g1.size() << " reference correspondences"
                      << std::endl;
        }

        std::ostringstream js;
        js << "{\n  \"dataset\": " << jsonString(dataset) << ",\n  \"n_pairs\": " << rows.size()
           << ",\n  \"extract_match_ms_per_pair\": " << jsonNumber(prepMs / std::max<size_t>(1, rows.size()))
           << ",\n  \"methods\": {";
        std::cout << std::left << std::setw(21) << "method" << std::setw(9) << "success" << std::setw(8) << "3D" << std::setw(9) << "correct"
                  << std::setw(10) << "h_err" << std::setw(10) << "sampson" << std::setw(11) << "precision"
                  << std::setw(9) << "rot" << std::setw(9) << "t" << "ms" << std::endl;
        bool firstMethod = true;
        for (const std::string& name : methods)
        {
            const std::vector<Row>& rs = all[name];
            std::vector<double> he, sa, pr, re, te, ms;
            int ok = 0, threeD = 0, correct = 0;
            for (const Row& r : rs)
            {
                ok += r.success;
                threeD += r.has3D;
                correct += r.correct;
                he.push_back(r.hError);
                sa.push_back(r.sampson);
                pr.push_back(r.precision);
                re.push_back(r.rotErr);
                te.push_back(r.tErr);
                ms.push_back(r.ms);
            }
            const double n = std::max<size_t>(1, rs.size());
            js << (firstMethod ? "\n" : ",\n") << "    " << jsonString(name) << ": {\"success_rate\": "
               << jsonNumber(ok / n) << ", \"correct_inliers\": " << correct << ", \"rate_3d\": " << jsonNumber(threeD / n) << ", \"median_h_error\": "
               << jsonNumber(median(he)) << ", \"median_sampson\": " << jsonNumber(median(sa))
               << ", \"median_precision\": " << jsonNumber(median(pr)) << ", \"median_rot_err_deg\": "
               << jsonNumber(median(re)) << ", \"median_t_err_deg\": " << jsonNumber(median(te))
               << ", \"median_ms\": " << jsonNumber(median(ms)) << "}";
            firstMethod = false;
            std::cout << std::left << std::setw(21) << name << std::setw(9) << ok / n << std::setw(8) << threeD / n << std::setw(9) << correct
                      << std::setw(10) << median(he) << std::setw(10) << median(sa) << std::setw(11) << median(pr)
                      << std::setw(9) << median(re) << std::setw(9) << median(te) << median(ms) << std::endl;
        }
        js << "\n  }\n}\n";
        closeWritten(out, outDir + "/pairs.csv");
        writeTextFile(outDir + "/summary.json", js.str());
        std::cout << "wrote " << outDir << "/{summary.json,pairs.csv}" << (figures ? " and pairs/*.jpg" : "") << std::endl;
    }
    catch (const cv::Exception& e)
    {
        std::cerr << "error: " << e.what() << std::endl;
        return 1;
    }
    return 0;
}
