# The ablation between the authors' code and the paper's text (docs/results.md, "What makes MQF
# win"). A is mqf_authors as it is, P is mqf (the paper's text, on the paper's team reward); each
# a_* arm sets one of A's settings back to P's (zoo_configs/mqf_authors.yml cites where each comes
# from). hyperparams are train --hyperparams entries; the policy_kwargs arms change one key of A's
# policy_kwargs (4 x 256 tanh, scale_by_norm, 10 000 samples). A, P, IQF and IQF-authors are the
# presets themselves, run in results/authors_settings and results/reproduction.
# The screen (experiments/ablation_screen.py, which prints the s* arms): the 12-run Plackett-Burman
# design of the 11 a_* settings, A with P's setting of every factor marked P in the label (factors
# in the order of the a_* arms); its twelfth row, all A, is arm A. One seed of the 12 rows
# estimates every main effect from 6 runs against 6.
#   python experiments/campaign.py run experiments/studies/ablation.yml --tier arms --commit
#   python experiments/campaign.py run experiments/studies/ablation.yml --tier screen --commit
#   python experiments/campaign.py run experiments/studies/ablation.yml --tier walkers --commit
out: results/ablation
logs: logs/ablation
arms:
  a_joint_minibatches:
    algo: mqf_authors
    label: MQF-authors, joint minibatches
    hyperparams:
      - independent_minibatches:False
  a_terminal_any:
    algo: mqf_authors
    label: MQF-authors, terminal any
    hyperparams:
      - mixed_terminal:any
  a_mse:
    algo: mqf_authors
    label: MQF-authors, MSE
    hyperparams:
      - loss:mse
  a_no_reward_clip:
    algo: mqf_authors
    label: MQF-authors, no reward clip
    hyperparams:
      - reward_clip:None
  a_linear_epsilon:
    algo: mqf_authors
    label: MQF-authors, linear epsilon
    hyperparams:
      - exploration_episode_power:None
      - exploration_initial_eps:1.0
      - exploration_final_eps:0.05
      - exploration_fraction:0.1
  a_uniform_warmup:
    algo: mqf_authors
    label: MQF-authors, uniform warm-up
    hyperparams:
      - warmup_policy:uniform
  a_unscaled_actions:
    algo: mqf_authors
    label: MQF-authors, unscaled stored actions
    hyperparams:
      - stored_action_scale:1.0
  a_tau_0.005:
    algo: mqf_authors
    label: MQF-authors, tau 0.005
    hyperparams:
      - tau:0.005
  a_3_layers:
    algo: mqf_authors
    label: MQF-authors, 3 layers
    hyperparams:
      - "policy_kwargs:dict(net_arch=[256,256,256],activation_fn=nn.Tanh,basis='polynomial',rank=2,scale_by_norm=True,n_action_samples=10000)"
  a_no_norm_scaling:
    algo: mqf_authors
    label: MQF-authors, no norm scaling
    hyperparams:
      - "policy_kwargs:dict(net_arch=[256,256,256,256],activation_fn=nn.Tanh,basis='polynomial',rank=2,scale_by_norm=False,n_action_samples=10000)"
  a_1000_samples:
    algo: mqf_authors
    label: MQF-authors, 1 000 samples
    hyperparams:
      - "policy_kwargs:dict(net_arch=[256,256,256,256],activation_fn=nn.Tanh,basis='polynomial',rank=2,scale_by_norm=True,n_action_samples=1000)"
  p_huber:
    algo: mqf
    label: MQF, Huber
    hyperparams:
      - loss:huber
  iqf_huber:
    algo: iqf
    label: IQF, Huber
    hyperparams:
      - loss:huber
  # IQF-authors and MQF-authors differ in the loss, the summed independent minibatches and the
  # terminal rule only; with a_mse this arm completes the 2 x 2 of {MQF-authors, IQF-authors} x
  # {Huber, MSE}: is A's gain over IQF-authors the loss or the summed update?
  iqf_authors_huber:
    algo: iqf_authors
    label: IQF-authors, Huber
    hyperparams:
      - loss:huber
  # iqf_authors_huber without the one emulated defect it keeps on the landmarks (actions stored
  # scaled by the acceleration): whether the best 2 x 2 cell's level needs that defect, i.e. whether
  # a user can have it from settings that are not defects.
  iqf_authors_huber_unscaled:
    algo: iqf_authors
    label: IQF-authors, Huber, unscaled stored actions
    hyperparams:
      - loss:huber
      - stored_action_scale:1.0
  # IQF-authors without that defect at its own (MSE) loss: with the three cells above, a 2 x 2 of
  # the loss and the stored actions' scale on independent learners (does Huber help without it?).
  iqf_authors_unscaled:
    algo: iqf_authors
    label: IQF-authors, unscaled stored actions
    hyperparams:
      - stored_action_scale:1.0
  s01:
    algo: mqf_authors
    label: Screen 01 (APAAAPPPAPP)
    hyperparams:
      - mixed_terminal:any
      - warmup_policy:uniform
      - stored_action_scale:1.0
      - tau:0.005
      - "policy_kwargs:dict(net_arch=[256,256,256,256],activation_fn=nn.Tanh,basis='polynomial',rank=2,scale_by_norm=False,n_action_samples=1000)"
  s02:
    algo: mqf_authors
    label: Screen 02 (PAAAPPPAPPA)
    hyperparams:
      - independent_minibatches:False
      - exploration_episode_power:None
      - exploration_initial_eps:1.0
      - exploration_final_eps:0.05
      - exploration_fraction:0.1
      - warmup_policy:uniform
      - stored_action_scale:1.0
      - "policy_kwargs:dict(net_arch=[256,256,256],activation_fn=nn.Tanh,basis='polynomial',rank=2,scale_by_norm=False,n_action_samples=10000)"
  s03:
    algo: mqf_authors
    label: Screen 03 (AAAPPPAPPAP)
    hyperparams:
      - reward_clip:None
      - exploration_episode_power:None
      - exploration_initial_eps:1.0
      - exploration_final_eps:0.05
      - exploration_fraction:0.1
      - warmup_policy:uniform
      - tau:0.005
      - "policy_kwargs:dict(net_arch=[256,256,256],activation_fn=nn.Tanh,basis='polynomial',rank=2,scale_by_norm=True,n_action_samples=1000)"
  s04:
    algo: mqf_authors
    label: Screen 04 (AAPPPAPPAPA)
    hyperparams:
      - loss:mse
      - reward_clip:None
      - exploration_episode_power:None
      - exploration_initial_eps:1.0
      - exploration_final_eps:0.05
      - exploration_fraction:0.1
      - stored_action_scale:1.0
      - tau:0.005
      - "policy_kwargs:dict(net_arch=[256,256,256,256],activation_fn=nn.Tanh,basis='polynomial',rank=2,scale_by_norm=False,n_action_samples=10000)"
  s05:
    algo: mqf_authors
    label: Screen 05 (APPPAPPAPAA)
    hyperparams:
      - mixed_terminal:any
      - loss:mse
      - reward_clip:None
      - warmup_policy:uniform
      - stored_action_scale:1.0
      - "policy_kwargs:dict(net_arch=[256,256,256],activation_fn=nn.Tanh,basis='polynomial',rank=2,scale_by_norm=True,n_action_samples=10000)"
  s06:
    algo: mqf_authors
    label: Screen 06 (PPPAPPAPAAA)
    hyperparams:
      - independent_minibatches:False
      - mixed_terminal:any
      - loss:mse
      - exploration_episode_power:None
      - exploration_initial_eps:1.0
      - exploration_final_eps:0.05
      - exploration_fraction:0.1
      - warmup_policy:uniform
      - tau:0.005
  s07:
    algo: mqf_authors
    label: Screen 07 (PPAPPAPAAAP)
    hyperparams:
      - independent_minibatches:False
      - mixed_terminal:any
      - reward_clip:None
      - exploration_episode_power:None
      - exploration_initial_eps:1.0
      - exploration_final_eps:0.05
      - exploration_fraction:0.1
      - stored_action_scale:1.0
      - "policy_kwargs:dict(net_arch=[256,256,256,256],activation_fn=nn.Tanh,basis='polynomial',rank=2,scale_by_norm=True,n_action_samples=1000)"
  s08:
    algo: mqf_authors
    label: Screen 08 (PAPPAPAAAPP)
    hyperparams:
      - independent_minibatches:False
      - loss:mse
      - reward_clip:None
      - warmup_policy:uniform
      - "policy_kwargs:dict(net_arch=[256,256,256,256],activation_fn=nn.Tanh,basis='polynomial',rank=2,scale_by_norm=False,n_action_samples=1000)"
  s09:
    algo: mqf_authors
    label: Screen 09 (APPAPAAAPPP)
    hyperparams:
      - mixed_terminal:any
      - loss:mse
      - exploration_episode_power:None
      - exploration_initial_eps:1.0
      - exploration_final_eps:0.05
      - exploration_fraction:0.1
      - "policy_kwargs:dict(net_arch=[256,256,256],activation_fn=nn.Tanh,basis='polynomial',rank=2,scale_by_norm=False,n_action_samples=1000)"
  s10:
    algo: mqf_authors
    label: Screen 10 (PPAPAAAPPPA)
    hyperparams:
      - independent_minibatches:False
      - mixed_terminal:any
      - reward_clip:None
      - tau:0.005
      - "policy_kwargs:dict(net_arch=[256,256,256],activation_fn=nn.Tanh,basis='polynomial',rank=2,scale_by_norm=False,n_action_samples=10000)"
  s11:
    algo: mqf_authors
    label: Screen 11 (PAPAAAPPPAP)
    hyperparams:
      - independent_minibatches:False
      - loss:mse
      - stored_action_scale:1.0
      - tau:0.005
      - "policy_kwargs:dict(net_arch=[256,256,256],activation_fn=nn.Tanh,basis='polynomial',rank=2,scale_by_norm=True,n_action_samples=1000)"
lines:
  # No a_terminal_any or a_no_reward_clip cells on 5A5L: the landmarks end at the time limit only
  # and pay at most 1 an agent a step, so either arm is A's run step for step
  # (tests/test_authors_settings.py::test_on_the_landmarks_the_terminal_rule_and_the_reward_clip_change_nothing).
  # On the walkers (falls end episodes, a fall costs -100) both settings act.
  - tier: arms
    env: LandmarkCapture-5A5L-v0
    budget: 50000
    seeds: 3
    arms: [a_joint_minibatches, a_mse, a_linear_epsilon, a_uniform_warmup, a_unscaled_actions, a_tau_0.005, a_3_layers, a_no_norm_scaling, a_1000_samples, p_huber, iqf_huber, iqf_authors_huber, iqf_authors_huber_unscaled, iqf_authors_unscaled]
  - tier: screen
    env: LandmarkCapture-5A5L-v0
    budget: 50000
    seeds: 1
    arms: [s01, s02, s03, s04, s05, s06, s07, s08, s09, s10, s11]
  # 2A1W at the authors' full budget, for the arms whose 5A5L effect is outside the seed noise
  # (issue's rule): IQF-authors with the Huber loss, both seeds above every IQF-authors seed.
  # A and IQF-authors on 2A1W are results/authors_settings' cells.
  - tier: walkers
    env: MultiWalkerLegs-2A1W-v0
    budget: 1000000
    seeds: 5
    arms: [iqf_authors_huber]
  # The two settings that act only where episodes end early and rewards are large (see the note
  # above the arms tier): A with each set back to the paper's, on 2A1W.
  - tier: walkers
    env: MultiWalkerLegs-2A1W-v0
    budget: 1000000
    seeds: 3
    arms: [a_terminal_any, a_no_reward_clip]
