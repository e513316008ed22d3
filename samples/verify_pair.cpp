// example_recog3d_verify_pair: the paper's two-view geometry for one image pair.
// image1 is the training view, image2 the query. Prints H1 (the best Hough bin's
// homography), H2 (a second plane from another bin), the Eq. 7 consistency error, F,
// the epipoles and, when intrinsics are given, the relative pose; draws the picture of
// the paper's Figure 4 (inliers of H1 and H2 in two colours, a few epipolar lines).
#include <opencv2/recog3d.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>

#include "sample_common.hpp"

#include <iostream>

namespace {

using namespace recog3d_samples;

const char* kKeys =
    "{help h usage ? |      | print this help }"
    "{K              |      | intrinsics of both cameras: a 3x3 matrix file (nine numbers, or .yml/.xml/.json) }"
    "{focal          | 0    | or: focal length in px, principal point at the image centre (0: no intrinsics) }"
    "{refine         | none | pose refinement: none, ceres or opengv }"
    "{out            |      | write the picture (PNG/JPEG) here }"
    "{@image1        |      | training view }"
    "{@image2        |      | query image }";

int refinementFromName(const std::string& name)
{
    const char* names[] = { "none", "ceres", "opengv" };  // in PoseRefinement's order
    for (int m = cv::POSE_REFINE_NONE; m <= cv::POSE_REFINE_OPENGV; m++)
        if (name == names[m])
            return m;
    CV_Error(cv::Error::StsBadArg, "--refine must be none, ceres or opengv, not " + name);
}

} // namespace

int main(int argc, char** argv)
{
    CommandLine cl(argc, argv, kKeys, "Two-view geometry of the paper for one image pair: H1, H2, F, epipoles, pose.",
                   { "@image1", "@image2" });
    if (cl.exitCode >= 0)
        return cl.exitCode;
    const cv::CommandLineParser& parser = cl.parser;
    try
    {
        const std::string path1 = parser.get<std::string>("@image1"), path2 = parser.get<std::string>("@image2");
        const cv::Mat im1 = cv::imread(path1, cv::IMREAD_GRAYSCALE), im2 = cv::imread(path2, cv::IMREAD_GRAYSCALE);
        if (im1.empty() || im2.empty())
            CV_Error(cv::Error::StsError, "cannot read " + (im1.empty() ? path1 : path2));

        cv::Ptr<cv::HoughRecognizer> rec = cv::HoughRecognizer::create();
        rec->addView(im1, stem(path1));
        rec->train();
        const std::string kPath = parser.get<std::string>("K");
        const double f = parser.get<double>("focal");
        const bool hasK = !kPath.empty() || f > 0;
        if (!kPath.empty())
            rec->setIntrinsics(readMatrixFile(kPath));
        else if (f > 0)  // one K for both cameras, with the principal point of image 2 (the query)
            rec->setIntrinsics(cv::Matx33d(f, 0, (im2.cols - 1) * 0.5, 0, f, (im2.rows - 1) * 0.5, 0, 0, 1));
        rec->getTwoPlane()->setPoseRefinement(refinementFromName(parser.get<std::string>("refine")));

        std::vector<cv::KeyPoint> kps;
        cv::Mat desc;
        std::vector<cv::DMatch> matches;
        rec->getDatabase()->detectAndCompute(im2, kps, desc);
        rec->getDatabase()->match(desc, matches);
        std::cout << kps.size() << " query keypoints, " << matches.size() << " matches after the ratio test\n";

        // The strict classifier, with the lenient acceptance switched off so that every
        // valid H1 goes through the two-plane check.
        rec->setMethod(cv::RECOG3D_HOMOGRAPHY_3D);
        rec->getHomographyVerifier()->setAcceptFraction(1.0);
        std::vector<cv::Detection> dets;
        rec->recognizeMatches(kps, matches, im2.size(), dets);
        if (dets.empty())
        {
            // No 3D-verified detection: show the best homography alone.
            rec->setMethod(cv::RECOG3D_HOMOGRAPHY);
            rec->recognizeMatches(kps, matches, im2.size(), dets);
        }
        if (dets.empty())
        {
            std::cout << "no valid homography between the images\n";
            return 0;
        }
        const cv::Detection& d = dets[0];
        const std::vector<cv::KeyPoint>& vk = rec->getDatabase()->viewKeypoints()[0];
        Figure fig;
        for (const cv::DMatch& m : d.inliers)
        {
            fig.a1.push_back(vk[m.trainIdx].pt);
            fig.b1.push_back(kps[m.queryIdx].pt);
        }
        std::cout << "H1 = " << cv::Mat(d.transform).reshape(1, 1) << "\n";
        std::cout << "H1 inliers: " << d.numInliers << " (" << d.inlierFraction * 100 << "% of the view's keypoints)\n";
        if (!d.has3D)
            std::cout << "no second plane consistent with H1 was found\n";
        else
        {
            const cv::TwoPlaneResult& g = d.geometry;
            for (int i : g.inliers2)
            {
                fig.a2.push_back(vk[matches[i].trainIdx].pt);
                fig.b2.push_back(kps[matches[i].queryIdx].pt);
            }
            std::cout << "H2 = " << cv::Mat(g.H2).reshape(1, 1) << "\nH2 inliers: " << g.inliers2.size() << "\n"
                      << "two-plane check: "
                      << (g.decision == cv::TWO_PLANE_CONSISTENT     ? "consistent"
                          : g.decision == cv::TWO_PLANE_INCONSISTENT ? "inconsistent"
                                                                     : "no 3D evidence")
                      << ", Eq. 7 error " << g.consistencyError
                      << " (max " << rec->getTwoPlane()->getMaxError() << "), relative error " << g.relativeError
                      << " (max " << rec->getTwoPlane()->getMaxRelativeError() << ", parallax " << g.parallax
                      << ")\n";
            if (g.decision == cv::TWO_PLANE_CONSISTENT)
            {
                fig.hasF = true;
                fig.F = g.F;
                std::cout << "F = " << cv::Mat(g.F).reshape(1, 1) << "\nepipole in image 1: " << g.epipole1
                          << ", in image 2: " << g.epipole2 << "\n"
                          << "median Sampson error of the H1 and H2 inliers: " << g.sampsonError << " px\n";
            }
            if (g.hasPose)
            {
                cv::Vec3d rvec;
                cv::Rodrigues(cv::Mat(g.R), rvec);
                std::cout << "rotation: " << cv::norm(rvec) * 180. / CV_PI << " deg about "
                          << rvec * (1. / std::max(cv::norm(rvec), 1e-12)) << "\n"
                          << "translation direction: " << g.t << "\n"
                          << "plane normals (image-1 camera): " << g.normal1 << ", " << g.normal2 << "\n";
            }
            else if (hasK && g.decision == cv::TWO_PLANE_CONSISTENT)
                std::cout << "the pose could not be recovered from F\n";
        }
        if (!parser.get<std::string>("out").empty())
        {
            drawFigure(im1, im2, fig, parser.get<std::string>("out"));
            std::cout << "picture: " << parser.get<std::string>("out") << "\n";
        }
    }
    catch (const cv::Exception& e)
    {
        std::cerr << "error: " << e.err << "\n";
        return 1;
    }
    return 0;
}
