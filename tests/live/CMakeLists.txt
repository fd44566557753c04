# test_live: sources, engine, sinks, player (loopback feeds are real TCP on 127.0.0.1).
# test_live_alloc: its own executable, since it replaces the global operator new.
mofrag_test(test_live SOURCES test_engine.cpp test_sources.cpp test_sinks.cpp test_player.cpp test_tracks.cpp
            test_face_parts.cpp test_pc2_units.cpp
            LIBS mofrag::live mofrag::capture)
# test_live_face_real: the mouth and unfolding on the ICT FaceKit and the real facial take
# (shared data, thousands of deformed frames: labelled `slow`, so the sanitizer run, where they
# took 13 of its 33 minutes of test time, leaves them to the release run).
mofrag_test(test_live_face_real SOURCES test_face_unfold.cpp test_face_mouth.cpp LIBS mofrag::live mofrag::capture LABELS slow)
mofrag_test(test_live_alloc SOURCES alloc_test.cpp LIBS mofrag::live)
# test_live_looks: the real facial take on the ICT FaceKit (teeth behind the lips, lashes on the
# lids); it binds the take with the mofrag binary, so it is labelled `slow`.
mofrag_test(test_live_looks SOURCES test_face_looks.cpp LIBS mofrag::live mofrag::capture LABELS slow)
if(TARGET mofrag)
  add_dependencies(test_live_looks mofrag)
endif()
# test_live_layouts: the broad deformation benchmark's gate and the real take's pops (shared
# data, thousands of frames: slow).
mofrag_test(test_live_layouts SOURCES test_face_layouts.cpp LIBS mofrag::live mofrag::capture LABELS slow)
