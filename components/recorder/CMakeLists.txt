# nrmc_recorder: recordings of DDS samples (recording.h: MCAP files, mcap/mcap.h),
# the recorder, the replay and its lockstep pacing, and `inspect`; the DDS
# calls themselves are runtime/raw_topic's. nrmc-record and nrmc-replay are
# thin mains over it.
add_library(nrmc_recorder STATIC recording.cc inspect.cc sample_json.cc recorder.cc replay.cc)
target_include_directories(nrmc_recorder PUBLIC ${PROJECT_SOURCE_DIR}/components)
target_link_libraries(nrmc_recorder PUBLIC nrmc_runtime nrmc_mcap nrmc_proto PRIVATE nrmc_idl_text nrmc_foxglove)

# nrmc_record_video: `nrmc-record video`, a recording as an MP4 (video.h): the
# views' geometry (foxglove), the plots' strip chart (experiment), OpenCV's
# videoio (its FFmpeg back-end: libavcodec's H.264).
add_library(nrmc_record_video STATIC video.cc)
target_link_libraries(nrmc_record_video PUBLIC nrmc_recorder PRIVATE nrmc_foxglove nrmc_experiment nrmc::opencv_videoio
                      nrmc::opencv_imgproc nrmc::opencv_imgcodecs)

add_executable(nrmc-record record_main.cc)
target_link_libraries(nrmc-record PRIVATE nrmc_recorder nrmc_record_video)
add_executable(nrmc-replay replay_main.cc)
target_link_libraries(nrmc-replay PRIVATE nrmc_recorder)
