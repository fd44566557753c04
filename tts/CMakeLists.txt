# Festival front end (libFestival + Edinburgh Speech Tools), used by sim/ and synth/.
# Debian ships libFestival only as a static archive; the speech tools are shared libraries
# that bring their own dependencies (ncurses/tinfo, ALSA, PulseAudio, OpenMP).
find_path(FESTIVAL_INCLUDE_DIR festival.h PATH_SUFFIXES festival REQUIRED)
find_path(EST_INCLUDE_DIR EST.h PATH_SUFFIXES speech_tools REQUIRED)
find_library(FESTIVAL_LIBRARY Festival REQUIRED)
find_library(ESTOOLS_LIBRARY estools REQUIRED)
find_library(ESTBASE_LIBRARY estbase REQUIRED)
find_library(ESTSTRING_LIBRARY eststring REQUIRED)
mofrag_module(tts PUBLIC mofrag::core PRIVATE Threads::Threads)
target_include_directories(mofrag_tts SYSTEM PRIVATE ${FESTIVAL_INCLUDE_DIR} ${EST_INCLUDE_DIR})
target_link_libraries(mofrag_tts PRIVATE ${FESTIVAL_LIBRARY} ${ESTOOLS_LIBRARY} ${ESTBASE_LIBRARY} ${ESTSTRING_LIBRARY})
