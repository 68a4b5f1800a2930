int lfsim_placeholder_scenes = 0;
