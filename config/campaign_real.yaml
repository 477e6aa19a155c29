# The real-image experiments: the shared labelled orthophotos, each tracked in its own light
# ("same") and under other light ("other": darker, warmer, blurred, JPEG 70, as a later flight
# sees it), the tracking image taken as aligned (registration: none). Canopies, the paper's
# parameters, every trajectory, 10 repetitions from global initialisation. The images are read
# from ../shared/data/real beside the repository; for your own orthophotos, list them the same
# way (a GeoTIFF carries its scale; another image takes resolution: M_PER_PX).
#   rosrun canopy_mcl run_campaign $(rospack find canopy_mcl)/config/campaign_real.yaml --out DIR
#   rosrun canopy_mcl report DIR
name: real_images
pairs:
  - {name: olive_puglia_229_same, map_image: ../../shared/data/real/olive_puglia_229.tif, tracking_image: ../../shared/data/real/olive_puglia_229.tif,
     registration: none, tracking_light: same}
  - {name: olive_puglia_229_other, map_image: ../../shared/data/real/olive_puglia_229.tif, tracking_image: ../../shared/data/real/olive_puglia_229.tif,
     registration: none, tracking_light: other}
  - {name: olive_puglia_6_same, map_image: ../../shared/data/real/olive_puglia_6.tif, tracking_image: ../../shared/data/real/olive_puglia_6.tif,
     registration: none, tracking_light: same}
  - {name: olive_puglia_6_other, map_image: ../../shared/data/real/olive_puglia_6.tif, tracking_image: ../../shared/data/real/olive_puglia_6.tif,
     registration: none, tracking_light: other}
  - {name: olive_puglia_27_same, map_image: ../../shared/data/real/olive_puglia_27.tif, tracking_image: ../../shared/data/real/olive_puglia_27.tif,
     registration: none, tracking_light: same}
  - {name: olive_puglia_27_other, map_image: ../../shared/data/real/olive_puglia_27.tif, tracking_image: ../../shared/data/real/olive_puglia_27.tif,
     registration: none, tracking_light: other}
  - {name: olive_puglia_59_same, map_image: ../../shared/data/real/olive_puglia_59.tif, tracking_image: ../../shared/data/real/olive_puglia_59.tif,
     registration: none, tracking_light: same}
  - {name: olive_puglia_59_other, map_image: ../../shared/data/real/olive_puglia_59.tif, tracking_image: ../../shared/data/real/olive_puglia_59.tif,
     registration: none, tracking_light: other}
  - {name: olive_puglia_156_same, map_image: ../../shared/data/real/olive_puglia_156.tif, tracking_image: ../../shared/data/real/olive_puglia_156.tif,
     registration: none, tracking_light: same}
  - {name: olive_puglia_156_other, map_image: ../../shared/data/real/olive_puglia_156.tif, tracking_image: ../../shared/data/real/olive_puglia_156.tif,
     registration: none, tracking_light: other}
  - {name: olive_puglia_501_same, map_image: ../../shared/data/real/olive_puglia_501.tif, tracking_image: ../../shared/data/real/olive_puglia_501.tif,
     registration: none, tracking_light: same}
  - {name: olive_puglia_501_other, map_image: ../../shared/data/real/olive_puglia_501.tif, tracking_image: ../../shared/data/real/olive_puglia_501.tif,
     registration: none, tracking_light: other}
  - {name: olive_puglia_611_same, map_image: ../../shared/data/real/olive_puglia_611.tif, tracking_image: ../../shared/data/real/olive_puglia_611.tif,
     registration: none, tracking_light: same}
  - {name: olive_puglia_611_other, map_image: ../../shared/data/real/olive_puglia_611.tif, tracking_image: ../../shared/data/real/olive_puglia_611.tif,
     registration: none, tracking_light: other}
  - {name: geosam2_google_small_orchard_same, map_image: ../../shared/data/real/geosam2_google_small_orchard.tif, tracking_image: ../../shared/data/real/geosam2_google_small_orchard.tif,
     registration: none, tracking_light: same}
  - {name: geosam2_google_small_orchard_other, map_image: ../../shared/data/real/geosam2_google_small_orchard.tif, tracking_image: ../../shared/data/real/geosam2_google_small_orchard.tif,
     registration: none, tracking_light: other}
trajectories: [narrow_passage, wide_passage, s_patrol, fork_patrol, series_of_tasks, coverage]
instances: [canopies]
noise:
  - {name: none}
repetitions: 10
seed: 1
time_limit: 900                # s per run; a run over it is recorded as failed
