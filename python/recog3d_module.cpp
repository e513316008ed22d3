// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// The Python module `recog3d`: the library on numpy arrays, beside any cv2 (Debian's
// python3-opencv included), without rebuilding OpenCV. Names and defaults are the C++
// ones. Arrays are checked at the boundary (dtype, shape, C order, emptiness: TypeError or
// ValueError); a cv::Exception becomes recog3d.error with its message. train(),
// recognize(), recognizeFeatures() and calibrate() release the GIL while they run.
#include <opencv2/recog3d.hpp>
#include <opencv2/features2d.hpp>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <cctype>
#include <string>
#include <vector>

namespace py = pybind11;

namespace {

//! A checked C-ordered array of dtype T, or a TypeError / ValueError naming `what`.
template <typename T> py::array_t<T> checkedArray(const py::handle& obj, const char* what, const char* dtypeName)
{
    if (!py::isinstance<py::array>(obj))
        throw py::type_error(std::string(what) + " must be a numpy array");
    const py::array a = py::reinterpret_borrow<py::array>(obj);
    if (!a.dtype().is(py::dtype::of<T>()))
        throw py::type_error(std::string(what) + " must have dtype " + dtypeName + ", not " +
                             py::str(a.dtype()).cast<std::string>());
    if (!(a.flags() & py::array::c_style))
        throw py::value_error(std::string(what) +
                              " must be C-contiguous (numpy.ascontiguousarray makes a copy that is)");
    if (a.size() == 0)
        throw py::value_error(std::string(what) + " is empty");
    return py::reinterpret_borrow<py::array_t<T> >(obj);
}

/** An 8-bit image, grey (H x W) or colour (H x W x 3, BGR as cv2 reads it, or x 4), as a Mat over
the array's memory: the caller keeps the array alive while the Mat is used. */
cv::Mat imageOf(const py::handle& obj)
{
    const py::array_t<uint8_t> a = checkedArray<uint8_t>(obj, "image", "uint8");
    if (a.ndim() == 2)
        return cv::Mat((int)a.shape(0), (int)a.shape(1), CV_8UC1, (void*)a.data());
    if (a.ndim() == 3 && (a.shape(2) == 1 || a.shape(2) == 3 || a.shape(2) == 4))
        return cv::Mat((int)a.shape(0), (int)a.shape(1), CV_8UC((int)a.shape(2)), (void*)a.data());
    throw py::value_error("image must be H x W (grey) or H x W x 3 (BGR) or x 4");
}

//! Descriptors: N x D float32 (SIFT) or N x B uint8 (ORB, AKAZE, BRISK).
cv::Mat descriptorsOf(const py::handle& obj)
{
    if (!py::isinstance<py::array>(obj))
        throw py::type_error("descriptors must be a numpy array");
    const py::array a = py::reinterpret_borrow<py::array>(obj);
    if (a.ndim() != 2)
        throw py::value_error("descriptors must be N x D (one row per keypoint)");
    if (a.dtype().is(py::dtype::of<float>()))
    {
        const py::array_t<float> f = checkedArray<float>(obj, "descriptors", "float32");
        return cv::Mat((int)f.shape(0), (int)f.shape(1), CV_32F, (void*)f.data());
    }
    const py::array_t<uint8_t> u = checkedArray<uint8_t>(obj, "descriptors", "float32 or uint8");
    return cv::Mat((int)u.shape(0), (int)u.shape(1), CV_8U, (void*)u.data());
}

/** Keypoints: a sequence of cv2.KeyPoint (or anything with their attributes), or an N x k float
array of x, y and optionally size, angle, response, octave. */
std::vector<cv::KeyPoint> keypointsOf(const py::handle& obj)
{
    std::vector<cv::KeyPoint> kps;
    if (py::isinstance<py::array>(obj))
    {
        const py::array_t<double, py::array::c_style | py::array::forcecast> a =
            py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(obj);
        if (!a || a.ndim() != 2 || a.shape(1) < 2 || a.shape(1) > 6)
            throw py::value_error("keypoints as an array must be N x 2..6: x, y, size, angle, response, octave");
        const auto r = a.unchecked<2>();
        const py::ssize_t k = a.shape(1);
        for (py::ssize_t i = 0; i < a.shape(0); i++)
            kps.emplace_back(cv::Point2f((float)r(i, 0), (float)r(i, 1)), k > 2 ? (float)r(i, 2) : 1.f,
                             k > 3 ? (float)r(i, 3) : -1.f, k > 4 ? (float)r(i, 4) : 0.f, k > 5 ? (int)r(i, 5) : 0);
        return kps;
    }
    if (!py::isinstance<py::sequence>(obj) || py::isinstance<py::str>(obj))
        throw py::type_error("keypoints must be a list of cv2.KeyPoint or an N x k array");
    for (const py::handle& h : py::reinterpret_borrow<py::sequence>(obj))
    {
        if (!py::hasattr(h, "pt") || !py::hasattr(h, "size"))
            throw py::type_error("each keypoint needs the attributes of cv2.KeyPoint (pt, size, angle, ...)");
        const py::tuple pt = h.attr("pt").cast<py::tuple>();
        cv::KeyPoint kp(cv::Point2f(pt[0].cast<float>(), pt[1].cast<float>()), h.attr("size").cast<float>());
        kp.angle = py::hasattr(h, "angle") ? h.attr("angle").cast<float>() : -1.f;
        kp.response = py::hasattr(h, "response") ? h.attr("response").cast<float>() : 0.f;
        kp.octave = py::hasattr(h, "octave") ? h.attr("octave").cast<int>() : 0;
        kp.class_id = py::hasattr(h, "class_id") ? h.attr("class_id").cast<int>() : -1;
        kps.push_back(kp);
    }
    return kps;
}

/** Matches: a sequence of cv2.DMatch, or an N x 2 or N x 3 integer array of queryIdx, trainIdx
and imgIdx. */
std::vector<cv::DMatch> matchesOf(const py::handle& obj)
{
    std::vector<cv::DMatch> out;
    if (py::isinstance<py::array>(obj))
    {
        const py::array a = py::reinterpret_borrow<py::array>(obj);
        if (a.dtype().kind() != 'i' && a.dtype().kind() != 'u')
            throw py::type_error("matches as an array must be integer: queryIdx, trainIdx[, imgIdx]");
        const py::array_t<long long, py::array::c_style | py::array::forcecast> m =
            py::array_t<long long, py::array::c_style | py::array::forcecast>::ensure(obj);
        if (m.ndim() != 2 || (m.shape(1) != 2 && m.shape(1) != 3))
            throw py::value_error("matches as an array must be N x 2 or N x 3: queryIdx, trainIdx[, imgIdx]");
        const auto r = m.unchecked<2>();
        for (py::ssize_t i = 0; i < m.shape(0); i++)
            out.emplace_back((int)r(i, 0), (int)r(i, 1), m.shape(1) == 3 ? (int)r(i, 2) : 0, 0.f);
        return out;
    }
    if (!py::isinstance<py::sequence>(obj) || py::isinstance<py::str>(obj))
        throw py::type_error("matches must be a list of cv2.DMatch or an N x 2/3 integer array");
    for (const py::handle& h : py::reinterpret_borrow<py::sequence>(obj))
    {
        if (!py::hasattr(h, "queryIdx") || !py::hasattr(h, "trainIdx"))
            throw py::type_error("each match needs the attributes of cv2.DMatch (queryIdx, trainIdx, imgIdx)");
        out.emplace_back(h.attr("queryIdx").cast<int>(), h.attr("trainIdx").cast<int>(),
                         py::hasattr(h, "imgIdx") ? h.attr("imgIdx").cast<int>() : 0,
                         py::hasattr(h, "distance") ? h.attr("distance").cast<float>() : 0.f);
    }
    return out;
}

//! A 3 x 3 matrix from any array-like of 9 numbers.
cv::Matx33d matx33Of(const py::handle& obj, const char* what)
{
    const py::array_t<double, py::array::c_style | py::array::forcecast> a =
        py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(obj);
    if (!a || a.size() != 9 || (a.ndim() != 2 && a.ndim() != 1))
        throw py::value_error(std::string(what) + " must be a 3 x 3 matrix");
    cv::Matx33d M;
    std::copy(a.data(), a.data() + 9, M.val);
    return M;
}

//! Points: an N x 2 float array (None: none).
cv::Mat pointsOf(const py::handle& obj, const char* what)
{
    if (obj.is_none())
        return cv::Mat();
    const py::array_t<double, py::array::c_style | py::array::forcecast> a =
        py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(obj);
    if (!a || a.ndim() != 2 || a.shape(1) != 2)
        throw py::value_error(std::string(what) + " must be an N x 2 array");
    return cv::Mat((int)a.shape(0), 2, CV_64F, (void*)a.data()).clone();
}

cv::Size sizeOf(const py::handle& obj)
{
    const py::tuple t = py::reinterpret_borrow<py::object>(obj).cast<py::tuple>();
    if (t.size() != 2)
        throw py::value_error("a size is (width, height)");
    return cv::Size(t[0].cast<int>(), t[1].cast<int>());
}

py::array_t<double> arrayOf(const cv::Matx33d& M)
{
    py::array_t<double> a({ 3, 3 });
    std::copy(M.val, M.val + 9, a.mutable_data());
    return a;
}

py::array_t<double> arrayOf(const cv::Vec3d& v)
{
    py::array_t<double> a(3);
    std::copy(v.val, v.val + 3, a.mutable_data());
    return a;
}

py::array_t<int> arrayOf(const std::vector<int>& v)
{
    py::array_t<int> a((py::ssize_t)v.size());
    std::copy(v.begin(), v.end(), a.mutable_data());
    return a;
}

//! Matches as an N x 3 int32 array: queryIdx, trainIdx, imgIdx (the view).
py::array_t<int> arrayOf(const std::vector<cv::DMatch>& matches)
{
    py::array_t<int> a({ (py::ssize_t)matches.size(), (py::ssize_t)3 });
    auto w = a.mutable_unchecked<2>();
    for (size_t i = 0; i < matches.size(); i++)
    {
        w(i, 0) = matches[i].queryIdx;
        w(i, 1) = matches[i].trainIdx;
        w(i, 2) = matches[i].imgIdx;
    }
    return a;
}

//! A Feature2D by name, as the model files name them (SIFT, ORB, AKAZE, BRISK); empty: none.
cv::Ptr<cv::Feature2D> detectorNamed(std::string name)
{
    std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) { return (char)std::toupper(c); });
    if (name.empty())
        return cv::Ptr<cv::Feature2D>();
    if (name == "SIFT")
        return cv::SIFT::create();
    if (name == "ORB")
        return cv::ORB::create(1500);
    if (name == "AKAZE")
        return cv::AKAZE::create();
    if (name == "BRISK")
        return cv::BRISK::create();
    throw py::value_error("detector must be 'SIFT', 'ORB', 'AKAZE' or 'BRISK', not '" + name + "'");
}

std::vector<cv::Mat> imagesOf(const py::sequence& seq, std::vector<py::object>& keepAlive)
{
    std::vector<cv::Mat> images;
    for (const py::handle& h : seq)
    {
        keepAlive.push_back(py::reinterpret_borrow<py::object>(h));
        images.push_back(imageOf(h));
    }
    return images;
}

template <typename T> std::vector<T> listOf(const py::handle& obj, const char* what)
{
    if (!py::isinstance<py::sequence>(obj) || py::isinstance<py::str>(obj))
        throw py::type_error(std::string(what) + " must be a list");
    return obj.cast<std::vector<T> >();
}

using cv::Detection;
using cv::HomographyHoughVerifier;
using cv::HoughRecognizer;
using cv::RocConvexHull;
using cv::TwoPlaneEpipolarConsistency;
using cv::TwoPlaneResult;
using cv::Verification;

void bindResults(py::module_& m)
{
    py::class_<Verification>(m, "Verification", "One cluster's verification (C++ cv::Verification).")
        .def(py::init<>())
        .def_readwrite("decision", &Verification::decision)
        .def_readwrite("numInliers", &Verification::numInliers)
        .def_readwrite("inlierFraction", &Verification::inlierFraction)
        .def_readwrite("score", &Verification::score)
        .def_readwrite("probability", &Verification::probability)
        .def_readwrite("cost", &Verification::cost)
        .def_readwrite("iterations", &Verification::iterations)
        .def_property(
            "transform", [](const Verification& v) { return arrayOf(v.transform); },
            [](Verification& v, const py::object& M) { v.transform = matx33Of(M, "transform"); })
        .def_property(
            "inliers", [](const Verification& v) { return arrayOf(v.inliers); },
            [](Verification& v, const std::vector<int>& idx) {
                v.inliers = idx;
                v.numInliers = (int)idx.size();
            });

    py::class_<TwoPlaneResult>(m, "TwoPlaneResult", "The two-plane check and pose (C++ cv::TwoPlaneResult).")
        .def(py::init<>())
        .def_readonly("decision", &TwoPlaneResult::decision)
        .def_readonly("flags", &TwoPlaneResult::flags)
        .def_readonly("consistencyError", &TwoPlaneResult::consistencyError)
        .def_readonly("parallax", &TwoPlaneResult::parallax)
        .def_readonly("relativeError", &TwoPlaneResult::relativeError)
        .def_readonly("parallaxPx", &TwoPlaneResult::parallaxPx)
        .def_readonly("sampsonError", &TwoPlaneResult::sampsonError)
        .def_readonly("eigenGap", &TwoPlaneResult::eigenGap)
        .def_property_readonly("H1", [](const TwoPlaneResult& r) { return arrayOf(r.H1); })
        .def_property_readonly("H2", [](const TwoPlaneResult& r) { return arrayOf(r.H2); })
        .def_property_readonly("F", [](const TwoPlaneResult& r) { return arrayOf(r.F); })
        .def_property_readonly("epipole1", [](const TwoPlaneResult& r) { return arrayOf(r.epipole1); })
        .def_property_readonly("epipole2", [](const TwoPlaneResult& r) { return arrayOf(r.epipole2); })
        .def_property_readonly("inliers2", [](const TwoPlaneResult& r) { return arrayOf(r.inliers2); })
        .def_readonly("secondSeeds", &TwoPlaneResult::secondSeeds)
        .def_readonly("hasPose", &TwoPlaneResult::hasPose)
        .def_property_readonly("E", [](const TwoPlaneResult& r) { return arrayOf(r.E); })
        .def_property_readonly("R", [](const TwoPlaneResult& r) { return arrayOf(r.R); })
        .def_property_readonly("t", [](const TwoPlaneResult& r) { return arrayOf(r.t); })
        .def_property_readonly("normal1", [](const TwoPlaneResult& r) { return arrayOf(r.normal1); })
        .def_property_readonly("normal2", [](const TwoPlaneResult& r) { return arrayOf(r.normal2); })
        .def_readonly("inverseDistance1", &TwoPlaneResult::inverseDistance1)
        .def_readonly("inverseDistance2", &TwoPlaneResult::inverseDistance2);

    py::class_<Detection>(m, "Detection", "One recognized object instance (C++ cv::Detection).")
        .def(py::init<>())
        .def_readwrite("view", &Detection::view)
        .def_readwrite("label", &Detection::label)
        .def_readwrite("score", &Detection::score)
        .def_readwrite("probability", &Detection::probability)
        .def_readwrite("classifierScores", &Detection::classifierScores)
        .def_readwrite("lenientScore", &Detection::lenientScore)
        .def_readwrite("support", &Detection::support)
        .def_readwrite("numInliers", &Detection::numInliers)
        .def_readwrite("inlierFraction", &Detection::inlierFraction)
        .def_readwrite("method", &Detection::method)
        .def_readwrite("decision", &Detection::decision)
        .def_property(
            "transform", [](const Detection& d) { return arrayOf(d.transform); },
            [](Detection& d, const py::object& M) { d.transform = matx33Of(M, "transform"); })
        .def_property_readonly("inliers", [](const Detection& d) { return arrayOf(d.inliers); },
                               "inlier matches, N x 3: query keypoint, view keypoint, view")
        .def_readonly("has3D", &Detection::has3D)
        .def_readonly("geometry", &Detection::geometry)
        .def("__repr__", [](const Detection& d) {
            return "<recog3d.Detection label='" + d.label + "' view=" + std::to_string(d.view) +
                   " score=" + std::to_string(d.score) + " inliers=" + std::to_string(d.numInliers) + ">";
        });

    py::class_<cv::RecognitionRates>(m, "RecognitionRates", "Rates of reports on labelled images.")
        .def_readonly("threshold", &cv::RecognitionRates::threshold)
        .def_readonly("positives", &cv::RecognitionRates::positives)
        .def_readonly("negatives", &cv::RecognitionRates::negatives)
        .def_readonly("truePositives", &cv::RecognitionRates::truePositives)
        .def_readonly("falsePositives", &cv::RecognitionRates::falsePositives)
        .def_readonly("wrongLabels", &cv::RecognitionRates::wrongLabels)
        .def_readonly("tpr", &cv::RecognitionRates::tpr)
        .def_readonly("fpr", &cv::RecognitionRates::fpr)
        .def_readonly("wrongLabelRate", &cv::RecognitionRates::wrongLabelRate);

    py::class_<cv::RocPoint>(m, "RocPoint", "One ROC point of a named classifier at a threshold.")
        .def(py::init<const std::string&, double, double, double>(), py::arg("classifier"), py::arg("fpr"),
             py::arg("tpr"), py::arg("threshold") = 0.)
        .def_readwrite("classifier", &cv::RocPoint::classifier)
        .def_readwrite("fpr", &cv::RocPoint::fpr)
        .def_readwrite("tpr", &cv::RocPoint::tpr)
        .def_readwrite("threshold", &cv::RocPoint::threshold);

    py::class_<cv::RocOperatingPoint>(m, "RocOperatingPoint", "A point on the ROC convex hull (a mixture).")
        .def(py::init<>())
        .def_readwrite("first", &cv::RocOperatingPoint::first)
        .def_readwrite("second", &cv::RocOperatingPoint::second)
        .def_readwrite("weightFirst", &cv::RocOperatingPoint::weightFirst)
        .def_readwrite("fpr", &cv::RocOperatingPoint::fpr)
        .def_readwrite("tpr", &cv::RocOperatingPoint::tpr);
}

void bindRecognizer(py::module_& m)
{
    py::class_<HoughRecognizer, std::shared_ptr<HoughRecognizer> >(
        m, "HoughRecognizer", "Lowe's recognizer with the paper's 3D extensions (C++ cv::HoughRecognizer).")
        .def_static(
            "create",
            [](const std::string& detector, int method) {
                std::shared_ptr<HoughRecognizer> rec = HoughRecognizer::create(detectorNamed(detector));
                rec->setMethod(method);
                return rec;
            },
            py::arg("detector") = "SIFT", py::arg("method") = (int)cv::RECOG3D_COMBINED,
            "detector: 'SIFT' (default), 'ORB' (1500 features), 'AKAZE' or 'BRISK'; method: a RECOG3D_* value")
        .def_static(
            "load",
            [](const std::string& path, const std::string& detector, bool mapIndex) {
                return std::shared_ptr<HoughRecognizer>(HoughRecognizer::load(
                    path, detectorNamed(detector), cv::Ptr<cv::DescriptorMatcher>(), "", mapIndex));
            },
            py::arg("path"), py::arg("detector") = "", py::arg("map_index") = false,
            "A model saved with save() (here or in C++); detector: as in create(), '' for the model's own; "
            "map_index: memory-map a FAISS inverted file's lists (C++ load(), mapIndex)")
        .def(
            "addView",
            [](HoughRecognizer& r, const py::object& image, const std::string& label) {
                return r.addView(imageOf(image), label);
            },
            py::arg("image"), py::arg("label"))
        .def(
            "addViewFeatures",
            [](HoughRecognizer& r, const py::object& keypoints, const py::object& descriptors, const std::string& label,
               const py::object& imageSize) {
                return r.addViewFeatures(keypointsOf(keypoints), descriptorsOf(descriptors), label, sizeOf(imageSize));
            },
            py::arg("keypoints"), py::arg("descriptors"), py::arg("label"), py::arg("imageSize"))
        .def("train", &HoughRecognizer::train, py::call_guard<py::gil_scoped_release>())
        .def(
            "recognize",
            [](const HoughRecognizer& r, const py::object& image) {
                const cv::Mat img = imageOf(image);
                std::vector<Detection> dets;
                py::gil_scoped_release release;
                r.recognize(img, dets);
                return dets;
            },
            py::arg("image"), "detections, highest score first")
        .def(
            "recognizeFeatures",
            [](const HoughRecognizer& r, const py::object& keypoints, const py::object& descriptors,
               const py::object& imageSize) {
                const std::vector<cv::KeyPoint> kps = keypointsOf(keypoints);
                const cv::Mat desc = descriptorsOf(descriptors);
                const cv::Size size = sizeOf(imageSize);
                std::vector<Detection> dets;
                py::gil_scoped_release release;
                r.recognizeFeatures(kps, desc, size, dets);
                return dets;
            },
            py::arg("keypoints"), py::arg("descriptors"), py::arg("imageSize"))
        .def(
            "calibrate",
            [](HoughRecognizer& r, const py::sequence& images, const py::object& labels, double costRatio) {
                std::vector<py::object> keepAlive;
                const std::vector<cv::Mat> imgs = imagesOf(images, keepAlive);
                const std::vector<std::string> l = listOf<std::string>(labels, "labels");
                py::gil_scoped_release release;
                return r.calibrate(imgs, l, costRatio);
            },
            py::arg("images"), py::arg("labels"), py::arg("costRatio") = 1.)
        .def("calibrateDetections", &HoughRecognizer::calibrateDetections, py::arg("best"), py::arg("labels"),
             py::arg("costRatio") = 1.)
        .def("calibrateCandidates", &HoughRecognizer::calibrateCandidates, py::arg("candidates"), py::arg("labels"),
             py::arg("costRatio") = 1.)
        .def(
            "applyOperatingPoint",
            [](const HoughRecognizer& r, std::vector<Detection> candidates) {
                r.applyOperatingPoint(candidates);
                return candidates;
            },
            py::arg("candidates"))
        .def("getMethod", &HoughRecognizer::getMethod)
        .def("setMethod", &HoughRecognizer::setMethod, py::arg("method"))
        .def("getOperatingClassifier", &HoughRecognizer::getOperatingClassifier)
        .def("setOperatingClassifier", &HoughRecognizer::setOperatingClassifier, py::arg("classifier"))
        .def("getOperatingThreshold", &HoughRecognizer::getOperatingThreshold)
        .def("setOperatingThreshold", &HoughRecognizer::setOperatingThreshold, py::arg("threshold"))
        .def("getAmbiguityRatio", &HoughRecognizer::getAmbiguityRatio)
        .def("setAmbiguityRatio", &HoughRecognizer::setAmbiguityRatio, py::arg("ratio"))
        .def("getMaxClusters", &HoughRecognizer::getMaxClusters)
        .def("setMaxClusters", &HoughRecognizer::setMaxClusters, py::arg("n"))
        .def(
            "setIntrinsics", [](HoughRecognizer& r, const py::object& K) { r.setIntrinsics(matx33Of(K, "K")); },
            py::arg("K"))
        .def(
            "setViewIntrinsics",
            [](HoughRecognizer& r, int view, const py::object& K) { r.setViewIntrinsics(view, matx33Of(K, "K")); },
            py::arg("view"), py::arg("K"))
        .def(
            "getHomographyVerifier",
            [](const HoughRecognizer& r) {
                return std::shared_ptr<HomographyHoughVerifier>(r.getHomographyVerifier());
            })
        .def("getTwoPlane",
             [](const HoughRecognizer& r) { return std::shared_ptr<TwoPlaneEpipolarConsistency>(r.getTwoPlane()); })
        .def("getNumViews", [](const HoughRecognizer& r) { return r.getDatabase()->getNumViews(); })
        .def("getIndex", [](const HoughRecognizer& r) { return std::string(r.getDatabase()->getIndex()); })
        .def("getBuiltIndex", [](const HoughRecognizer& r) { return std::string(r.getDatabase()->getBuiltIndex()); })
        .def("getIndexParameters",
             [](const HoughRecognizer& r) { return std::string(r.getDatabase()->getIndexParameters()); })
        .def(
            "setIndexParameters",
            [](HoughRecognizer& r, const std::string& parameters) { r.getDatabase()->setIndexParameters(parameters); },
            py::arg("parameters"), "ViewDatabase::setIndexParameters(): FAISS search parameters, e.g. 'nprobe=16'")
        .def(
            "setIndex", [](HoughRecognizer& r, const std::string& engine) { r.getDatabase()->setIndex(engine); },
            py::arg("engine"), "ViewDatabase::setIndex(): a FAISS factory string ('' for the kd-tree); train() after")
        .def(
            "trainIndex",
            [](HoughRecognizer& r, const py::object& descriptors) {
                const cv::Mat sample = descriptorsOf(descriptors);
                py::gil_scoped_release release;
                r.getDatabase()->trainIndex(sample);
            },
            py::arg("descriptors"), "ViewDatabase::trainIndex(): train the FAISS index once, apart from the views")
        .def("isIndexTrainedApart", [](const HoughRecognizer& r) { return r.getDatabase()->isIndexTrainedApart(); })
        .def("isIndexMapped", [](const HoughRecognizer& r) { return r.getDatabase()->isIndexMapped(); })
        .def("getLabelsPerKeypoint", [](const HoughRecognizer& r) { return r.getDatabase()->getLabelsPerKeypoint(); })
        .def(
            "setLabelsPerKeypoint", [](HoughRecognizer& r, int n) { r.getDatabase()->setLabelsPerKeypoint(n); },
            py::arg("n"), "ViewDatabase::setLabelsPerKeypoint(): matches kept per query keypoint, one per label")
        .def(
            "removeLabel",
            [](HoughRecognizer& r, const std::string& label) { return r.getDatabase()->removeLabel(label); },
            py::arg("label"), "ViewDatabase::removeLabel(): its views stop matching at once; returns how many")
        .def("empty", &HoughRecognizer::empty)
        .def("save", [](const HoughRecognizer& r, const std::string& path) { r.save(path); }, py::arg("path"));
}

void bindVerifiers(py::module_& m)
{
    py::class_<HomographyHoughVerifier, std::shared_ptr<HomographyHoughVerifier> >(
        m, "HomographyHoughVerifier", "The homography fit of one Hough cluster (paper 3.2.1).")
        .def_static(
            "create",
            [](double sigma, double inlierThreshold, double scaleTolerance, double orientationTolerance, int minInliers,
               double acceptFraction, int maxIterations, int maxFitIterations, double maxScaleChange) {
                return std::shared_ptr<HomographyHoughVerifier>(HomographyHoughVerifier::create(
                    sigma, inlierThreshold, scaleTolerance, orientationTolerance, minInliers, acceptFraction,
                    maxIterations, maxFitIterations, maxScaleChange));
            },
            py::arg("sigma") = 1.5, py::arg("inlierThreshold") = 3., py::arg("scaleTolerance") = 0.5,
            py::arg("orientationTolerance") = 30., py::arg("minInliers") = 6, py::arg("acceptFraction") = 0.3,
            py::arg("maxIterations") = 5, py::arg("maxFitIterations") = 20, py::arg("maxScaleChange") = 10.)
        .def(
            "verify",
            [](const HomographyHoughVerifier& v, const py::object& queryKeypoints, const py::object& trainKeypoints,
               const py::object& matches, const std::vector<int>& seed, const py::object& seedTransform,
               const py::object& trainSize, const py::object& querySize) {
                const cv::Matx33d S =
                    seedTransform.is_none() ? cv::Matx33d::zeros() : matx33Of(seedTransform, "seedTransform");
                return v.verify(keypointsOf(queryKeypoints), keypointsOf(trainKeypoints), matchesOf(matches), seed, S,
                                sizeOf(trainSize), sizeOf(querySize));
            },
            py::arg("queryKeypoints"), py::arg("trainKeypoints"), py::arg("matches"), py::arg("seed"),
            py::arg("seedTransform") = py::none(), py::arg("trainSize") = py::make_tuple(0, 0),
            py::arg("querySize") = py::make_tuple(0, 0),
            "seed: indices into matches; seedTransform None: the seed's least-squares similarity")
        .def("getSigma", &HomographyHoughVerifier::getSigma)
        .def("setSigma", &HomographyHoughVerifier::setSigma, py::arg("px"))
        .def("getInlierThreshold", &HomographyHoughVerifier::getInlierThreshold)
        .def("setInlierThreshold", &HomographyHoughVerifier::setInlierThreshold, py::arg("px"))
        .def("getMinInliers", &HomographyHoughVerifier::getMinInliers)
        .def("setMinInliers", &HomographyHoughVerifier::setMinInliers, py::arg("n"))
        .def("getAcceptFraction", &HomographyHoughVerifier::getAcceptFraction)
        .def("setAcceptFraction", &HomographyHoughVerifier::setAcceptFraction, py::arg("fraction"));

    py::class_<TwoPlaneEpipolarConsistency, std::shared_ptr<TwoPlaneEpipolarConsistency> >(
        m, "TwoPlaneEpipolarConsistency", "The 3D check of two homographies and the pose (paper 3.2.2).")
        .def_static(
            "create",
            [](double maxError, double minEigenGap, int maxSecondClusters, double maskRadius, double maxRelativeError) {
                return std::shared_ptr<TwoPlaneEpipolarConsistency>(TwoPlaneEpipolarConsistency::create(
                    maxError, minEigenGap, maxSecondClusters, maskRadius, maxRelativeError));
            },
            py::arg("maxError") = 0.03, py::arg("minEigenGap") = 0.02, py::arg("maxSecondClusters") = 10,
            py::arg("maskRadius") = 4., py::arg("maxRelativeError") = 0.3)
        .def(
            "evaluate",
            [](const TwoPlaneEpipolarConsistency& c, const py::object& H1, const py::object& H2,
               const py::object& points1, const py::object& points2, const py::object& trainSize) {
                return c.evaluate(matx33Of(H1, "H1"), matx33Of(H2, "H2"), pointsOf(points1, "points1"),
                                  pointsOf(points2, "points2"), sizeOf(trainSize));
            },
            py::arg("H1"), py::arg("H2"), py::arg("points1") = py::none(), py::arg("points2") = py::none(),
            py::arg("trainSize") = py::make_tuple(0, 0), "Eq. 4-7 on a homography pair")
        .def(
            "verify",
            [](const TwoPlaneEpipolarConsistency& c, const py::object& queryKeypoints, const py::object& trainKeypoints,
               const py::object& matches, const Verification& first, const std::vector<std::vector<int> >& candidates,
               const std::shared_ptr<HomographyHoughVerifier>& verifier, const py::object& trainSize,
               const py::object& querySize) {
                if (!verifier)
                    throw py::value_error("verifier must be a HomographyHoughVerifier");
                return c.verify(keypointsOf(queryKeypoints), keypointsOf(trainKeypoints), matchesOf(matches), first,
                                candidates, cv::Ptr<HomographyHoughVerifier>(verifier), sizeOf(trainSize),
                                sizeOf(querySize));
            },
            py::arg("queryKeypoints"), py::arg("trainKeypoints"), py::arg("matches"), py::arg("first"),
            py::arg("candidates"), py::arg("verifier"), py::arg("trainSize"), py::arg("querySize"),
            "the second-plane search after `first` (H1): candidates are further clusters, as indices into matches")
        .def(
            "computePose",
            [](const TwoPlaneEpipolarConsistency& c, TwoPlaneResult result, const py::object& K1, const py::object& K2,
               const py::object& points1, const py::object& points2) {
                const bool ok = c.computePose(result, matx33Of(K1, "K1"), matx33Of(K2, "K2"),
                                              pointsOf(points1, "points1"), pointsOf(points2, "points2"));
                return py::make_tuple(ok, result);
            },
            py::arg("result"), py::arg("K1"), py::arg("K2"), py::arg("points1"), py::arg("points2"),
            "(ok, result with the pose)")
        .def("getMaxError", &TwoPlaneEpipolarConsistency::getMaxError)
        .def("setMaxError", &TwoPlaneEpipolarConsistency::setMaxError, py::arg("maxError"))
        .def("getMaxSecondClusters", &TwoPlaneEpipolarConsistency::getMaxSecondClusters)
        .def("setMaxSecondClusters", &TwoPlaneEpipolarConsistency::setMaxSecondClusters, py::arg("n"))
        .def("getRobustSecondSeed", &TwoPlaneEpipolarConsistency::getRobustSecondSeed)
        .def("setRobustSecondSeed", &TwoPlaneEpipolarConsistency::setRobustSecondSeed, py::arg("on"))
        .def("getPoseRefinement", &TwoPlaneEpipolarConsistency::getPoseRefinement)
        .def("setPoseRefinement", &TwoPlaneEpipolarConsistency::setPoseRefinement, py::arg("method"));

    py::class_<RocConvexHull, std::shared_ptr<RocConvexHull> >(m, "RocConvexHull",
                                                              "The ROC convex hull of classifiers (paper 3.3).")
        .def_static("create", []() { return std::shared_ptr<RocConvexHull>(RocConvexHull::create()); })
        .def("addPoint", &RocConvexHull::addPoint, py::arg("classifier"), py::arg("fpr"), py::arg("tpr"),
             py::arg("threshold") = 0.)
        .def("addCurve", &RocConvexHull::addCurve, py::arg("classifier"), py::arg("fpr"), py::arg("tpr"),
             py::arg("thresholds"))
        .def("hull", &RocConvexHull::hull)
        .def("optimalPoint", &RocConvexHull::optimalPoint, py::arg("slope"))
        .def("pointAtFpr", &RocConvexHull::pointAtFpr, py::arg("fpr"))
        .def_static("isoPerformanceSlope", &RocConvexHull::isoPerformanceSlope, py::arg("costFalsePositive"),
                    py::arg("costFalseNegative"), py::arg("negatives"), py::arg("positives"))
        .def_static("choose", &RocConvexHull::choose, py::arg("op"), py::arg("u"))
        .def("clear", &RocConvexHull::clear);
}

void bindConstants(py::module_& m)
{
    const std::pair<const char*, int> constants[] = {
        { "RECOG3D_LOWE", cv::RECOG3D_LOWE },
        { "RECOG3D_HOMOGRAPHY", cv::RECOG3D_HOMOGRAPHY },
        { "RECOG3D_HOMOGRAPHY_3D", cv::RECOG3D_HOMOGRAPHY_3D },
        { "RECOG3D_COMBINED", cv::RECOG3D_COMBINED },
        { "COMBINED_TIERED", cv::COMBINED_TIERED },
        { "COMBINED_LOWE", cv::COMBINED_LOWE },
        { "COMBINED_H1_INLIERS", cv::COMBINED_H1_INLIERS },
        { "COMBINED_H1_ACCEPTED", cv::COMBINED_H1_ACCEPTED },
        { "COMBINED_STRICT", cv::COMBINED_STRICT },
        { "COMBINED_NUM_CLASSIFIERS", cv::COMBINED_NUM_CLASSIFIERS },
        { "DETECTION_LENIENT", cv::DETECTION_LENIENT },
        { "DETECTION_STRICT", cv::DETECTION_STRICT },
        { "VERIFY_REJECT", cv::VERIFY_REJECT },
        { "VERIFY_ACCEPT", cv::VERIFY_ACCEPT },
        { "VERIFY_UNDECIDED", cv::VERIFY_UNDECIDED },
        { "TWO_PLANE_NO_3D_EVIDENCE", cv::TWO_PLANE_NO_3D_EVIDENCE },
        { "TWO_PLANE_CONSISTENT", cv::TWO_PLANE_CONSISTENT },
        { "TWO_PLANE_INCONSISTENT", cv::TWO_PLANE_INCONSISTENT },
        { "POSE_REFINE_NONE", cv::POSE_REFINE_NONE },
        { "POSE_REFINE_CERES", cv::POSE_REFINE_CERES },
        { "POSE_REFINE_OPENGV", cv::POSE_REFINE_OPENGV },
    };
    for (const std::pair<const char*, int>& c : constants)
        m.attr(c.first) = c.second;
}

} // namespace

PYBIND11_MODULE(recog3d, m)
{
    m.doc() = "recog3d: object and scene recognition with 3D constraints, on numpy arrays beside cv2";
    static py::exception<cv::Exception> error(m, "error");
    py::register_exception_translator([](std::exception_ptr p) {
        try
        {
            if (p)
                std::rethrow_exception(p);
        }
        catch (const cv::Exception& e)
        {
            error(e.what());
        }
    });
    bindResults(m);
    bindRecognizer(m);
    bindVerifiers(m);
    bindConstants(m);
    m.def("recognitionRates", &cv::recognitionRates, py::arg("reported"), py::arg("labels"),
          "TPR and wrong-label rate over positives, FPR over negatives, of one report per image");
    m.def("recognitionRoc", &cv::recognitionRoc, py::arg("reported"), py::arg("scores"), py::arg("labels"),
          "recognitionRates at each distinct score, highest first");
}
