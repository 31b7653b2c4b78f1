# nrmc_video_source: real video in (docs/design.md, "Real video in"): a camera's
# calibration from OpenCV's YAML (calibration.h) and the frames of a video file
# or a camera as mono8 images of the calibrated size (frame_source.h). No DDS.
add_library(nrmc_video_source STATIC calibration.cc frame_source.cc)
target_include_directories(nrmc_video_source PUBLIC ${PROJECT_SOURCE_DIR}/components)
target_link_libraries(nrmc_video_source PUBLIC nrmc_core PRIVATE nrmc::opencv_videoio nrmc::opencv_imgproc
                      nrmc::opencv_calib3d)

# nrmc-video-source: the component in place of camera-sim (video_source_node.h).
add_library(nrmc_video_source_node STATIC video_source_node.cc)
target_link_libraries(nrmc_video_source_node PUBLIC nrmc_video_source nrmc_runtime nrmc_config)
add_executable(nrmc-video-source main.cc)
target_link_libraries(nrmc-video-source PRIVATE nrmc_video_source_node)
