// example_recog3d_tutorial: the code of doc/tutorial.markdown, from box.png to a
// 3D-verified detection with pose. The tutorial quotes it between the //! [name] marks.
//   example_recog3d_tutorial [opencv-doc data folder]
#include <opencv2/recog3d.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>

#include <iostream>

int main(int argc, char** argv)
{
    const std::string data = argc > 1 ? argv[1] : "/usr/share/doc/opencv-doc/examples/data";
    try
    {
        //! [train]
        cv::Ptr<cv::HoughRecognizer> recognizer = cv::HoughRecognizer::create();  // SIFT + FLANN
        recognizer->setMethod(cv::RECOG3D_HOMOGRAPHY);
        recognizer->addView(cv::imread(data + "/box.png", cv::IMREAD_GRAYSCALE), "box");
        recognizer->train();
        //! [train]

        //! [recognize]
        std::vector<cv::Detection> detections;
        recognizer->recognize(cv::imread(data + "/box_in_scene.png", cv::IMREAD_GRAYSCALE), detections);
        for (const cv::Detection& d : detections)
            std::cout << d.label << ": " << d.numInliers << " inliers, " << d.inlierFraction * 100
                      << "% of the view's keypoints, decision " << d.decision << "\n"
                      << "H1 (box.png -> scene) = " << cv::Mat(d.transform).reshape(1, 1) << "\n";
        //! [recognize]
        if (detections.empty())
            CV_Error(cv::Error::StsError, "the box was not found");

        //! [verify3d]
        cv::Ptr<cv::HoughRecognizer> street = cv::HoughRecognizer::create();
        street->setMethod(cv::RECOG3D_HOMOGRAPHY_3D);
        street->addView(cv::imread(data + "/leuvenA.jpg", cv::IMREAD_GRAYSCALE), "leuven");
        street->train();
        // An iPhone 6 (35 mm-equivalent focal length 29 mm) at 751x563 px: f = 751 * 29 / 36.
        street->setIntrinsics(cv::Matx33d(605, 0, 375, 0, 605, 281, 0, 0, 1));
        if (cv::TwoPlaneEpipolarConsistency::isPoseRefinementAvailable(cv::POSE_REFINE_CERES))
            street->getTwoPlane()->setPoseRefinement(cv::POSE_REFINE_CERES);
        std::vector<cv::Detection> found;
        street->recognize(cv::imread(data + "/leuvenB.jpg", cv::IMREAD_GRAYSCALE), found);
        //! [verify3d]
        if (found.empty())
            CV_Error(cv::Error::StsError, "the street was not recognized");

        //! [pose]
        const cv::Detection& d = found[0];
        if (d.has3D && d.geometry.decision == cv::TWO_PLANE_CONSISTENT)
        {
            const cv::TwoPlaneResult& g = d.geometry;
            std::cout << "3D-verified: " << d.numInliers << " + " << g.inliers2.size() << " inliers on two planes, "
                      << "Eq. 7 error " << g.consistencyError << "\n";
            if (g.hasPose)
            {
                cv::Vec3d rvec;
                cv::Rodrigues(cv::Mat(g.R), rvec);
                std::cout << "rotation " << cv::norm(rvec) * 180 / CV_PI << " deg, translation direction " << g.t
                          << ", median Sampson error " << g.sampsonError << " px\n";
            }
        }
        //! [pose]

        //! [roc]
        // The paper's SLAM ROC points (section 4.1.2): which classifier for which costs?
        cv::Ptr<cv::RocConvexHull> hull = cv::RocConvexHull::create();
        hull->addCurve("extension", { 0., 0.09 }, { 0.52, 0.74 }, { 2., 1. });
        hull->addCurve("lowe", { 0., 0.20 }, { 0.19, 0.87 }, { 30., 10. });
        // A false positive costs 3 times a false negative; 1 positive per 2 negatives.
        const double slope = cv::RocConvexHull::isoPerformanceSlope(3., 1., 2., 1.);
        const cv::RocOperatingPoint op = hull->optimalPoint(slope);
        std::cout << "slope " << slope << ": use " << op.first.classifier << " at threshold " << op.first.threshold
                  << " (FPR " << op.fpr << ", TPR " << op.tpr << ")\n";
        //! [roc]
    }
    catch (const cv::Exception& e)
    {
        std::cerr << "error: " << e.err << "\n";
        return 1;
    }
    return 0;
}
