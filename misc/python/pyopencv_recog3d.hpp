// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// Included by OpenCV's Python binding generator: names for the vectors of recog3d's
// result structs, which the generated code converts element by element.
#ifdef HAVE_OPENCV_RECOG3D
typedef std::vector<cv::Detection> vector_Detection;
typedef std::vector<cv::HoughCluster> vector_HoughCluster;
typedef std::vector<cv::RocPoint> vector_RocPoint;
typedef std::vector<cv::RecognitionRates> vector_RecognitionRates;
typedef std::vector<std::vector<int> > vector_vector_int;
#endif
