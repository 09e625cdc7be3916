"""OpenGL rendering of the demo (imported only by play and render, never headless).

Modules without OpenGL (testable anywhere): ``camera`` (matrices, the
follow/orbit camera, project/unproject), ``picking`` (mouse rays cast at the
ground), ``geometry`` (unit meshes, instance transforms, terrain colours and
chunks), ``scene`` (this frame's instances read from the simulation).

Modules that need a GL 3.3 core context: ``gl`` (programs, VAO/VBO meshes,
instancing, framebuffers), ``shaders`` (GLSL sources), ``hud`` (pygame.font
text as textures), ``renderer`` (the frame: shadow pass, terrain, obstacles,
spiders, gizmos, sky, HUD) and ``window`` (the pygame window and context).
"""
