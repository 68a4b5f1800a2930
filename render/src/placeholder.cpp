int lfsim_placeholder_render = 0;
