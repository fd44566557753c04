# test_align: the phone table, lexicon files, bad recordings and `mofrag label` end to end.
# test_align_accuracy: phone boundaries on Festival speech with known timing, two voices, and
# flagging of wrong-sentence takes; phone boundaries on recordings of real speakers against
# their published labels (tests/data/real_speech) (labelled `slow`: Festival and PocketSphinx
# under the sanitizers take minutes; about 30 s in release).
mofrag_test(test_align SOURCES test_label.cpp LIBS mofrag::align mofrag::replay mofrag::tts nlohmann_json::nlohmann_json)
mofrag_test(test_align_accuracy SOURCES test_accuracy.cpp LIBS mofrag::align LABELS slow)
target_compile_definitions(test_align PRIVATE MOFRAG_REAL_SPEECH_DIR="${PROJECT_SOURCE_DIR}/tests/data/real_speech")
target_compile_definitions(test_align_accuracy PRIVATE MOFRAG_REAL_SPEECH_DIR="${PROJECT_SOURCE_DIR}/tests/data/real_speech")
