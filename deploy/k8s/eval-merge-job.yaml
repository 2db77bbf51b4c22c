# The shards of deploy/k8s/eval-indexed-job.yaml merged into /runs/eval/merged
# (docs/distributed.md, "Kubernetes"). Apply it once that Job is complete:
#
#   kubectl wait --for=condition=complete --timeout=24h job/rememnav-eval
#   kubectl apply -f deploy/k8s/eval-merge-job.yaml
#   kubectl logs job/rememnav-merge
#
# `rememnav eval merge` refuses unless the directories are every shard of one run, exactly once;
# the list below is shard-0 … shard-7, one per completion index of the eval Job.
apiVersion: batch/v1
kind: Job
metadata:
  name: rememnav-merge
spec:
  backoffLimit: 0
  template:
    spec:
      restartPolicy: Never
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
      containers:
        - name: merge
          image: rememnav:0.1.0
          args:
            - eval
            - merge
            - --out
            - /runs/eval/merged
            - /runs/eval/shard-0
            - /runs/eval/shard-1
            - /runs/eval/shard-2
            - /runs/eval/shard-3
            - /runs/eval/shard-4
            - /runs/eval/shard-5
            - /runs/eval/shard-6
            - /runs/eval/shard-7
          env:
            - name: NO_COLOR
              value: "1"
          resources:
            requests:
              cpu: "1"
              memory: 1Gi
          volumeMounts:
            - name: runs
              mountPath: /runs
      volumes:
        - name: runs
          persistentVolumeClaim:
            claimName: rememnav-runs
