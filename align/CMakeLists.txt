# Labelling recorded speech: PocketSphinx (libpocketsphinx, SphinxBase's MFCC front end, the
# US English acoustic model and CMU dictionary from pocketsphinx-en-us) forced onto the prompt
# for word boundaries, Festival's rendering of the prompt time-warped onto the recording for
# the phone boundaries inside the words.
pkg_check_modules(POCKETSPHINX REQUIRED pocketsphinx sphinxbase)
pkg_get_variable(POCKETSPHINX_MODELDIR pocketsphinx modeldir)
# Debian's pocketsphinx.pc names /usr/include/sphinxbase, which the multiarch package does not
# have (its headers are under /usr/include/<triplet>/sphinxbase): keep the folders that exist.
set(sphinx_includes)
foreach(d ${POCKETSPHINX_INCLUDE_DIRS})
  if(IS_DIRECTORY ${d})
    list(APPEND sphinx_includes ${d})
  endif()
endforeach()
mofrag_module(align PUBLIC mofrag::core mofrag::replay mofrag::tts nlohmann_json::nlohmann_json
  PRIVATE ${POCKETSPHINX_LINK_LIBRARIES})
target_include_directories(mofrag_align SYSTEM PRIVATE ${sphinx_includes})
target_compile_definitions(mofrag_align PRIVATE MOFRAG_SPHINX_MODELDIR="${POCKETSPHINX_MODELDIR}")
