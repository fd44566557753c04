mofrag_module(core PUBLIC Eigen3::Eigen Threads::Threads)
