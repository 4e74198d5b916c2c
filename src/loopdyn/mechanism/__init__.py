"""General mechanisms: any Pinocchio tree with loop closures, actuated joints and an
optional task frame (Angeles Sect. 12.2). ``model`` (the constant model and its
checks), ``kinematics`` (closures, T, assembly), ``dynamics`` (inverse dynamics),
``stewart`` (the Stewart descriptions as mechanisms); loaders beside them."""
