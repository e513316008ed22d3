// A downstream program: links the installed opencv_recog3d and runs one stage.
#include <opencv2/recog3d.hpp>
#include <iostream>

int main()
{
    cv::Ptr<cv::HoughRecognizer> recognizer = cv::HoughRecognizer::create();
    std::cout << recognizer->getDefaultName() << std::endl;
    return recognizer->getDefaultName() == "Recog3D_HoughRecognizer" ? 0 : 1;
}
