"""
The grid-world study's figures, in the form the paper shows them (PAPER.md section 5).

- ``gridworld_trajectories.png``: the goal-conditioned agent with and without feedback.
- ``gridworld_uncertainty.png``: epistemic uncertainty along each policy's trajectory with
  feedback, per observation space and model, obstacle-in-view ticks shaded.
- ``gridworld_uncertainty_maps.png``: the uncertainty with the agent on each cell of a map.
- ``gridworld_visual.png``: the visual world and the CNNs' uncertainty along a path with the
  obstacle in the image and with it taken out.

Each function takes the study (``remove_nav.runners.gridworld_study.Study``) and a path;
matplotlib is only imported here, with the Agg backend.
"""

import pathlib

import numpy as np

from remove_sim.gridworld import shortest_path
from remove_sim.gridworld_observations import local_image, render

_NEAR = 2


def _pyplot():
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib import pyplot
    return pyplot


def _draw_map(ax, grid_map):
    """Draw the map: walls dark grey, the unseen obstacle brick red, start and goal marked."""
    from matplotlib.colors import ListedColormap
    picture = grid_map.walls().astype(int) + 2 * grid_map.obstacles
    ax.imshow(picture, cmap=ListedColormap(['white', '0.35', '#b5442c']), vmin=0, vmax=2)
    ax.plot(grid_map.start[1], grid_map.start[0], 'o', color='tab:green', ms=9, label='start')
    ax.plot(grid_map.goal[1], grid_map.goal[0], '*', color='gold', mec='k', ms=14,
            label='goal')
    ax.set_xticks([])
    ax.set_yticks([])


def _path(ax, cells, **style):
    rows, cols = zip(*cells)
    ax.plot(cols, rows, **style)


def _pick(study, space, prefer=('random_forest', 'cnn_mc_dropout')):
    for model in prefer:
        if (space, model) in study.trained:
            return study.trained[space, model]
    return None


def draw_trajectories(study, path, maps=3, model=None):
    """
    Draw the goal-conditioned policy's trajectories with and without feedback.

    :param model: draw that model's; None: the forest's.
    """
    trained = (study.trained.get(('goal_conditioned', model)) if model else None) \
        or _pick(study, 'goal_conditioned') or next(iter(study.trained.values()))
    n = min(maps, len(study.evaluation_maps))
    plt = _pyplot()
    fig, axes = plt.subplots(1, n, figsize=(4.2 * n, 4.6), squeeze=False)
    for i, ax in enumerate(axes[0]):
        with_fb, without = trained.with_feedback[i], trained.without_feedback[i]
        _draw_map(ax, with_fb.grid_map)
        _path(ax, without.cells, color='tab:red', lw=4, alpha=0.6,
              label=f'without feedback ({"reached" if without.reached else "stuck"})')
        if not without.reached:
            ax.plot(without.cells[-1][1], without.cells[-1][0], 'X', color='tab:red', ms=12)
        _path(ax, with_fb.cells, color='tab:blue', lw=1.8,
              label=f'with feedback ({"reached" if with_fb.reached else "failed"})')
        for h in with_fb.helps:
            ax.plot(h.cell[1], h.cell[0], 'D', color='darkorange', mec='k', ms=8)
        said = '; '.join(f'"{h.instruction}"' for h in with_fb.helps if h.instruction)
        ax.set_title(f'map {i}: asked {len(with_fb.helps)}x\n{said}', fontsize=8)
        ax.legend(loc='upper left', fontsize=7, framealpha=0.9)
    fig.suptitle(f'{trained.space} {trained.model}: without feedback the agent runs into the '
                 'unseen obstacle; with feedback (orange: help requests) it goes around',
                 fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.94))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _shade_near(ax, distance):
    near = distance <= _NEAR
    for t in np.flatnonzero(near):
        ax.axvspan(t - 0.5, t + 0.5, color='0.85', lw=0)


def draw_uncertainty(study, path, map_index=0):
    """Epistemic uncertainty along each policy's trajectory with feedback on one map."""
    spaces = list(dict.fromkeys(k[0] for k in study.trained))
    models = list(dict.fromkeys(k[1] for k in study.trained))
    plt = _pyplot()
    size = (5.5 * len(models), 2.3 * len(spaces))
    fig, axes = plt.subplots(len(spaces), len(models), figsize=size, squeeze=False,
                             sharex=True)
    for i, space in enumerate(spaces):
        for j, model in enumerate(models):
            ax = axes[i][j]
            trained = study.trained.get((space, model))
            if trained is None:
                ax.set_visible(False)
                continue
            e = trained.with_feedback[map_index]
            _shade_near(ax, e.obstacle_distance)
            ax.plot(np.arange(e.ticks), e.epistemic, '.-', color='tab:blue')
            feedback = [t for t, m in enumerate(e.modes) if m == 'feedback']
            ax.plot(feedback, e.epistemic[feedback], 's', color='tab:green', ms=4,
                    label='executing feedback')
            for h in e.helps:
                ax.axvline(h.tick, color='darkorange', lw=2, label='help request')
            ax.axhline(trained.changepoint.baseline, color='k', lw=0.8, ls=':',
                       label='obstacle-free level')
            ax.set_title(f'{space}, {model}: AUROC {trained.metrics["auroc"]:.2f}', fontsize=9)
            ax.set_ylabel('epistemic [nats]')
            if i == 0 and j == 0:
                handles, labels = ax.get_legend_handles_labels()
                unique = dict(zip(labels, handles))
                ax.legend(unique.values(), unique.keys(), fontsize=7, loc='upper right')
    for ax in axes[-1]:
        ax.set_xlabel(f'tick (grey: unseen obstacle within {_NEAR} cells)')
    fig.suptitle(f'Uncertainty along the trajectory with feedback, map {map_index}',
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def draw_uncertainty_maps(study, path, map_index=0):
    """Draw the epistemic uncertainty with the agent on each free cell of one map."""
    spaces = list(dict.fromkeys(k[0] for k in study.trained))
    models = list(dict.fromkeys(k[1] for k in study.trained))
    grid_map = study.evaluation_maps[map_index]
    plt = _pyplot()
    fig, axes = plt.subplots(len(models), len(spaces), figsize=(3.6 * len(spaces),
                                                                3.4 * len(models)),
                             squeeze=False)
    for i, model in enumerate(models):
        values = [study.trained[s, model].cell_uncertainty[map_index].values()
                  for s in spaces if (s, model) in study.trained]
        top = max(max(v) for v in values) if values else 1.0
        for j, space in enumerate(spaces):
            ax = axes[i][j]
            trained = study.trained.get((space, model))
            if trained is None:
                ax.set_visible(False)
                continue
            picture = np.full((grid_map.side, grid_map.side), np.nan)
            for cell, value in trained.cell_uncertainty[map_index].items():
                picture[cell] = value
            shown = ax.imshow(picture, cmap='magma', vmin=0.0, vmax=max(top, 1e-6))
            blocked = np.ma.masked_where(~grid_map.blocked(), grid_map.obstacles + 1.0)
            ax.imshow(blocked, cmap='Greys', vmin=0, vmax=2.5)
            ax.plot(grid_map.goal[1], grid_map.goal[0], '*', color='gold', mec='k', ms=12)
            ax.set_title(f'{space}\n{model}', fontsize=9)
            ax.set_xticks([])
            ax.set_yticks([])
        fig.colorbar(shown, ax=list(axes[i]), shrink=0.8, label='epistemic [nats]')
    fig.suptitle('Uncertainty with the agent on each cell (the unseen obstacle dark grey, '
                 'walls grey)', fontsize=10)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def draw_visual(study, path, map_index=0):
    """Draw the visual world, and the CNNs' uncertainty with and without the obstacle in view."""
    cnns = [study.trained[k] for k in study.trained
            if k[1].startswith('cnn') and k[0] in ('goal_conditioned', 'global')]
    grid_map = study.evaluation_maps[map_index]
    cells, _ = shortest_path(grid_map)
    cells = cells[:-1]
    clear = grid_map.without_obstacles()
    distance = grid_map.obstacle_distance()
    near = [c for c in cells if distance[c] <= 1]
    plt = _pyplot()
    fig = plt.figure(figsize=(12, 4.2))
    grid = fig.add_gridspec(2, 4, width_ratios=[1.4, 0.7, 0.7, 2.6])
    ax = fig.add_subplot(grid[:, 0])
    image = render(grid_map.grid(grid_map.start))
    ax.imshow(image, cmap='gray', vmin=0, vmax=255)
    offset = (image.shape[0] - grid_map.side * 7) // 2
    rows, cols = zip(*cells)
    ax.plot(np.array(cols) * 7 + offset + 3, np.array(rows) * 7 + offset + 3, color='tab:blue')
    ax.set_title('100 x 100 image, true shortest path', fontsize=8)
    ax.axis('off')
    for k, (cell, title) in enumerate(((cells[0], 'local image, far'),
                                       (near[0] if near else cells[-1], 'local image, near'))):
        ax = fig.add_subplot(grid[0, 1 + k])
        ax.imshow(local_image(render(grid_map.grid(cell)), grid_map.side, cell, 5),
                  cmap='gray', vmin=0, vmax=255)
        ax.set_title(title, fontsize=8)
        ax.set_xticks([])
        ax.set_yticks([])
        ax = fig.add_subplot(grid[1, 1 + k])
        ax.imshow(local_image(render(clear.grid(cell)), grid_map.side, cell, 5), cmap='gray',
                  vmin=0, vmax=255)
        ax.set_title('same, obstacle removed', fontsize=8)
        ax.set_xticks([])
        ax.set_yticks([])
    ax = fig.add_subplot(grid[:, 3])
    _shade_near(ax, np.array([distance[c] for c in cells]))
    colors = ('tab:blue', 'tab:red', 'tab:green', 'tab:purple', 'tab:orange', 'tab:brown')
    for trained, color in zip(cnns, colors):
        observer, policy = trained.observer, trained.policy
        with_obstacle = policy.act(observer.batch([grid_map] * len(cells), cells)).epistemic
        without = policy.act(observer.batch([clear] * len(cells), cells)).epistemic
        name = f'{trained.space} {trained.model}'
        ax.plot(with_obstacle, '.-', color=color, label=f'{name}: obstacle in the world')
        ax.plot(without, ':', color=color, label=f'{name}: obstacle removed')
    ax.set_xlabel(f'step along the path (grey: obstacle within {_NEAR} cells)')
    ax.set_ylabel('epistemic [nats]')
    ax.legend(fontsize=7)
    ax.set_title('CNN policies, with and without the obstacle', fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def draw_all(study, out) -> list:
    """Every figure into the folder ``out``; returns the paths written."""
    out = pathlib.Path(out)
    written = []
    figures = [('gridworld_trajectories.png', draw_trajectories),
               ('gridworld_uncertainty.png', draw_uncertainty),
               ('gridworld_uncertainty_maps.png', draw_uncertainty_maps)]
    if any(k[1].startswith('cnn') for k in study.trained):
        figures.append(('gridworld_visual.png', draw_visual))
    if ('goal_conditioned', 'cnn_ensemble') in study.trained:
        figures.append(('gridworld_trajectories_visual.png',
                        lambda st, p: draw_trajectories(st, p, model='cnn_ensemble')))
    for name, draw in figures:
        draw(study, out / name)
        written.append(out / name)
    return written
