"""``agribot live --pose-plugin live_fake_plugin``: registers the fake pose backend with the frames of
replay_fakes' waving worker, for the SIGTERM test's subprocess (the images carry their index)."""

from replay_fakes import register_fake, simulated_people, wave_mission

register_fake(simulated_people(wave_mission(duration=14.0))[0])
